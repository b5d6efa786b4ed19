"""What every study stands on: atomic writes, results tables that survive interruption,
the worker backends, manifests and sets of files, signal handling and provenance.

Nothing here computes physics; the studies beside this package use it to write results
that are never lost or mixed when a run fails, is interrupted or resumed.
"""
