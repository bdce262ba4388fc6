"""The problems of the study (they use :mod:`shooting.engine` and :mod:`shooting.models` only).

===================  ===========================================================================
cases                the paper's five cases P1-P5 (Table 3) as model configurations and flags
paper                the paper's published values (Tables 4-5, the steady-state text), references
profiles             the altitude profiles and throttle of Eqs. (23), (41)-(42)
steady_reference     the steady-state reference of each case (the savings' denominator)
parameterized        the parameterized optima P1-P5 (Tables 3-5, Figs. 4-12)
smd                  the spring-mass-damper analogy (Table 2, Figs. 2-3)
cruise               the exact optimal-control problem (the TPBVP of the periodic and damped cruise)
===================  ===========================================================================
"""
