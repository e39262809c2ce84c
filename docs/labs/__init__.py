"""Package data, installed as ``hri_data.labs`` (located by ``hri_core.resources``)."""
