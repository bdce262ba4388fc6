"""The study's pipelines: the paper's tables, the exact stage and ``reproduce``.

Imports flow one way: ``shooting.commands`` (argument parsing and printing) -> ``shooting.study``
(pipelines) -> ``shooting.problems`` (the problems) -> ``shooting.engine``, ``shooting.models``.

==========  ==================================================================================
steady      the steady-state references of every case, as text and as Markdown
table2      Table 2 (spring-mass-damper): results, text tables, JSON/CSV, Figs. 2-3
table5      Table 5 (parameterized P1-P5): results, text tables, JSON/CSV, Figs. 4-12
exact       the exact periodic and damped TPBVP solutions and their report
reproduce   all stages with logs, ``report.md`` and ``reproduce.json``
progress    the one progress display of the optimizations (a telemetry sink)
output      JSON text (numpy converted, non-finite as null) and plain-text tables
==========  ==================================================================================
"""
