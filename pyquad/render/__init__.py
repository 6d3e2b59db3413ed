"""Rendering: results into files. ``tables`` (Markdown, CSV, LaTeX), ``figures`` (the
paper's figures and the Monte Carlo box plot), ``plots`` (one run), ``report``
(``report.md`` of ``reproduce``) and ``files`` (output names, writers, JSON load/save).

A renderer reads ``pyquad.results`` types and never imports a study. Import the module you
need; nothing is re-exported here, so tables never pull in matplotlib.
"""
