"""Files on disk, one home: deterministic JSON, atomic writes, weights and their fingerprints."""

from hypertasr.io.atomic import atomic_write, atomic_write_bytes, atomic_write_text
from hypertasr.io.fingerprint import fingerprint, param_counts
from hypertasr.io.jsonfile import dumps_json, read_json, write_json
from hypertasr.io.weights import load_weights, read_weights, save_weights

__all__ = [
    "atomic_write", "atomic_write_bytes", "atomic_write_text", "dumps_json", "fingerprint", "load_weights",
    "param_counts", "read_json", "read_weights", "save_weights", "write_json",
]
