"""Runnable studies (Table 5.1, sweeps, benchmarks) and the ``admissible`` command line."""
