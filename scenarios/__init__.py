"""Package data, installed as ``hri_data.scenarios`` (located by ``hri_core.resources``)."""
