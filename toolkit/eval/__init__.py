"""Evaluation on held-out obstacle shapes: suites, rollouts, metrics, figures, reports."""
