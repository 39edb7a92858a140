from __future__ import annotations

import pytest

import physfield as pf


@pytest.fixture
def short_cfg() -> pf.Config:
    """The paper preset cut to 10 s, so a test episode takes milliseconds."""
    return pf.Config.preset("paper").with_overrides({"episode.duration": 10.0})
