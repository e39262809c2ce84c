"""Package data, installed as ``hri_data.populations`` (located by ``hri_core.resources``)."""
