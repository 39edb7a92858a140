"""The config's schema as the core declares it (``config/schema.rs``): every number's
allowed range and why, the rules between keys, every enumerated key's variants, and what
each policy input means. The configuration reference prints it; the pydantic sections take
their enums from it, or are checked against it by a test."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

from physfield import _core

__all__ = ["Schema", "schema"]


@dataclass(frozen=True)
class Schema:
    #: key -> (range as errors write it, e.g. ``(0, 1000]``, and why).
    ranges: dict[str, tuple[str, str]]
    #: key -> the rule, for numbers whose range depends on other keys or modes.
    rules: dict[str, str]
    #: key -> its variants, in declaration order.
    enums: dict[str, tuple[str, ...]]
    #: policy input -> what it reads.
    inputs: dict[str, str]


@functools.cache
def schema() -> Schema:
    """The core's schema (read once)."""
    raw = json.loads(_core.config_schema())
    return Schema(
        ranges={r["key"]: (r["range"], r["reason"]) for r in raw["ranges"]},
        rules={r["key"]: r["range"] for r in raw["rules"]},
        enums={key: tuple(variants) for key, variants in raw["enums"]},
        inputs=dict(raw["inputs"]),
    )
