"""Stable hashes: the one home of derived seeds and configuration fingerprints.

Both are the SHA-256 of a canonical text, so they are the same on every machine and run (Python's
``hash`` is salted per process and must not be used for either).
"""
from __future__ import annotations

import hashlib
import json


def derive_seed(*parts) -> int:
    """A 32-bit seed from ``parts`` joined by ':' (e.g. ``derive_seed(master_seed, "session", name)``):
    the first 8 hex digits of the SHA-256, independent of job order."""
    return int(hashlib.sha256(":".join(map(str, parts)).encode()).hexdigest()[:8], 16)


def config_hash(cfg) -> str:
    """16 hex digits identifying a JSON-able configuration (keys sorted)."""
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()[:16]
