"""The probes' and the study's docs are written here from tiny fixtures, many pools per
test: their IQM intervals use far fewer bootstrap resamples than a real study's (each pool
costs about a second at 2000). The IQM itself does not depend on the resamples."""

import pytest

from experiments import results


@pytest.fixture(autouse=True)
def few_bootstrap_resamples(monkeypatch):
    monkeypatch.setattr(results, "IQM_REPS", 100)
