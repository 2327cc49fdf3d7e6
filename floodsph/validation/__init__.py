"""Validation: the study's problems and classic checks, run, scored against their references, reported.

- :mod:`floodsph.validation.problems` — one spec per problem (case, times, references, tolerance);
- :mod:`floodsph.validation.scoring` — the error measures and per-problem scorers (definitions in
  its docstring);
- :mod:`floodsph.validation.jet` — the dyed-jet spread at the free surface;
- :mod:`floodsph.validation.report` — ``report.md``, PNG figures and the JSON summary;
- :mod:`floodsph.validation.cli` — the ``floodsph validate`` command (:func:`validate`).
"""
