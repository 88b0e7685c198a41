"""Shared test settings: deterministic hypothesis runs sized for a 2-core machine."""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "robolang", max_examples=150, deadline=None, derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("robolang")
