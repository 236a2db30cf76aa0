"""Simulated experiments: the paper's evaluation from the command line (``afs-study simulate``).

``spec`` validates what to run, ``runner`` runs the trials through joblib, ``report`` writes the
tables and plots, ``command`` is the thin CLI on top. The method itself lives in ``app.afs``.
"""
