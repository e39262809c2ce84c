"""Package data, installed as ``hri_data.static`` (located by ``hri_core.resources``)."""
