"""The paper's printed forms and the verdicts on them (sympy and numpy only).

- :mod:`.forms`: Eqs. (1)-(16) typed once, as printed (typos included).
- :mod:`.verification`: each printed form against its derivation, with a verdict.
"""
