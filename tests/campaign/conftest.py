"""Campaign fixtures: one local Ray instance for the whole test run (started only when a test asks)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def ray_local():  # type: ignore[no-untyped-def]
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]'); the Ray backend's "
                              "tests need it")
    if not ray.is_initialized():
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()
