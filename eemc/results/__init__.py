"""The results reports: whole-pipeline runs that regenerate ``docs/synthesis_results.md``
and ``docs/style_results.md`` with their renders, and the training reports.

They synthesize (:mod:`eemc.synthesis`) and render (:mod:`eemc.render`, the
simulation's camera and scenes), or read a training's result, so they sit in a layer
above all of these (docs/architecture.md).

- :mod:`eemc.results.synthesis_report` -- every method on the neutral and the other
  baselines (``scripts/synthesis_report.py``).
- :mod:`eemc.results.style_report` -- the style method's generalisation test
  (``scripts/style_report.py``).
- :mod:`eemc.results.classifier_report`, :mod:`eemc.results.generators_report` -- the
  figures, JSON report and results table of a classifier or generator training
  (``python -m eemc train classifier`` / ``train generators``, after the training).
"""
