"""Shared fixtures of the engine tests: a recording telemetry sink."""
import pytest

from engine_support import RecordingSink  # noqa: F401 (used by the fixture)


@pytest.fixture
def sink():
    return RecordingSink()
