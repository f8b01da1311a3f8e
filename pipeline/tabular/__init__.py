"""Tabular RL on a known finite MDP: exact solvers (``dp``), the fast fused engine (``engine``)
and the scoring of a learned table against the optimum (``scoring``)."""
