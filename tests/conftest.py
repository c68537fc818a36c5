"""Shared test settings: Hypothesis profiles ``ci`` and ``thorough``."""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", derandomize=True, max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("thorough", max_examples=2000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
# mutmut reruns the covering tests once per mutant: few, fixed examples.
settings.register_profile("mutation", derandomize=True, max_examples=10, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
# Commands synthesize in this process unless a test asks for Dask (--workers or
# --scheduler): an embedded LocalCluster per command costs seconds.
os.environ.setdefault("CERTIFY_WORKERS", "0")
