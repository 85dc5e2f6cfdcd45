"""The results reports: whole-pipeline runs that regenerate ``docs/synthesis_results.md``
and ``docs/style_results.md`` with their renders.

They synthesize (:mod:`eemc.synthesis`) and render (:mod:`eemc.render`, the
simulation's camera and scenes), so they sit in a layer above both
(docs/architecture.md).

- :mod:`eemc.results.synthesis_report` -- every method on the neutral and the other
  baselines (``scripts/synthesis_report.py``).
- :mod:`eemc.results.style_report` -- the style method's generalisation test
  (``scripts/style_report.py``).
"""
