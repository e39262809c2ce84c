"""Package data, installed as ``hri_data.studies`` (located by ``hri_core.resources``)."""
