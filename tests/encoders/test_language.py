import hashlib
import json

import numpy as np
import pytest
import torch

from hypertasr.encoders.language import DIM, EmbeddingTable, LanguageEncoder, write_embeddings

INSTRUCTIONS = ["pick up the red cube", "stack the blue cube on the green cube", "pick up the blue cube"]


@pytest.fixture(scope="module")
def encoder():
    return LanguageEncoder(max_length=12)


def test_shapes_dtypes_and_mask(encoder):
    tokens, mask, pooled = encoder.embed(INSTRUCTIONS)
    assert tokens.shape == (3, 12, DIM) and tokens.dtype == torch.float32
    assert mask.shape == (3, 12) and mask.dtype == torch.bool
    assert pooled.shape == (3, DIM) and pooled.dtype == torch.float32
    # [CLS] pick up the red cube [SEP] = 7 tokens; the stack instruction (10 tokens) fills 10 of 12
    assert mask.sum(1).tolist() == [7, 10, 7]
    assert torch.all(tokens[~mask] == 0) and torch.all(tokens[mask].abs().sum(-1) > 0)
    assert torch.allclose(pooled.norm(dim=1), torch.ones(3), atol=1e-6)


def test_deterministic_and_independent_of_batch(encoder):
    a = encoder.embed(INSTRUCTIONS)
    b = encoder.embed(INSTRUCTIONS)
    c = encoder.embed(INSTRUCTIONS[1:2])
    for x, y in zip(a, b, strict=True):
        assert torch.equal(x, y)
    for x, y in zip(a, c, strict=True):
        assert torch.equal(x[1:2], y)


def test_different_instructions_differ(encoder):
    _, _, pooled = encoder.embed(INSTRUCTIONS)
    sim = pooled @ pooled.T
    assert (sim - torch.eye(3)).abs().max() < 0.999
    assert sim[0, 2] > sim[0, 1]  # red/blue cube pick-up are closer than pick vs stack
    assert not torch.equal(pooled[0], pooled[2])


def test_truncation_keeps_pooled_from_full_sentence(encoder):
    long = "use the long stick to pull the small yellow cube all the way onto the round target"
    short = LanguageEncoder.__new__(LanguageEncoder)
    short.__dict__.update(encoder.__dict__)
    short.max_length = 4
    t4, m4, p4 = short.embed([long])
    t12, m12, p12 = encoder.embed([long])
    assert m4.sum() == 4 and torch.equal(t4[0], t12[0, :4]) and torch.equal(p4, p12)


def test_matches_sentence_transformers(encoder):
    from sentence_transformers import SentenceTransformer

    st = SentenceTransformer(str(encoder.model_dir), device="cpu", local_files_only=True)
    ref = st.encode(INSTRUCTIONS, convert_to_tensor=True)
    _, _, pooled = encoder.embed(INSTRUCTIONS)
    assert torch.allclose(pooled, ref.float(), atol=1e-5)


def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_write_embeddings_is_deterministic_and_order_free(encoder, tmp_path):
    idx = write_embeddings(INSTRUCTIONS + INSTRUCTIONS[:1], tmp_path / "a", max_length=12, encoder=encoder)
    write_embeddings(list(reversed(INSTRUCTIONS)), tmp_path / "b", max_length=12, encoder=encoder)
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    assert sorted(_digest(tmp_path / "a")) == ["index.json", "mask.npy", "pooled.npy", "tokens.npy"]
    on_disk = json.loads((tmp_path / "a/index.json").read_text())
    assert on_disk == idx and idx["rows"] == {s: i for i, s in enumerate(sorted(INSTRUCTIONS))}
    assert idx["truncated"] == [] and idx["dim"] == DIM and len(idx["model_fingerprint"]) == 64
    assert np.load(tmp_path / "a/tokens.npy").shape == (3, 12, DIM)
    table = EmbeddingTable(tmp_path / "a")
    got = table.lookup(INSTRUCTIONS)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # write_embeddings pins 1 thread; the bits depend on the thread count
    try:
        want = encoder.embed(INSTRUCTIONS)
    finally:
        torch.set_num_threads(threads)
    for x, y in zip(got, want, strict=True):
        assert torch.equal(x, y)
    with pytest.raises(KeyError, match="not embedded"):
        table.lookup(["open the drawer"])
    with pytest.raises(ValueError, match="max_length"):
        write_embeddings(INSTRUCTIONS, tmp_path / "c", max_length=16, encoder=encoder)
