"""Studies: many runs of one scenario over a grid of its keys and/or a population of
simulated humans, on a pool of local processes or a Ray cluster (``hri study``).

- :mod:`.spec`: the study file, validated, and its runs;
- :mod:`.worker`: one run → table rows, on a worker's cached plants;
- :mod:`.engines` (local pool, inline), :mod:`.ray_engine` (optional extra);
- :mod:`.results`: the journal and the tables; :mod:`.runner`: run and resume;
- :mod:`.report`: ``report.html``.
"""
