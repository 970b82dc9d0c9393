"""Body of the ``language`` stage."""

from __future__ import annotations

import logging
from pathlib import Path

from hypertasr.config.params import Params
from hypertasr.encoders.language import write_embeddings
from hypertasr.sim.registry import suite_instructions

log = logging.getLogger(__name__)


def run_language(params: Params, out_dir: str | Path) -> dict:
    """Frozen MiniLM embeddings of every instruction of every variation of the suite; returns the index."""
    instructions = suite_instructions(params.tasks)
    log.info("embedding %d instructions with frozen MiniLM", len(instructions))
    return write_embeddings(instructions, Path(out_dir), max_length=params.language.max_length)
