"""Bad params get an error naming the key, before any simulator starts."""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hypertasr import stage
from hypertasr.config import ParamsError, load_params
from hypertasr.profiles import deep_merge, resolve_profile

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path: Path, **overrides) -> Path:
    data = resolve_profile("toy", ROOT)
    for dotted, value in overrides.items():
        *head, last = dotted.split("__")
        d = data
        for h in head:
            d = d[h]
        d[last] = value
    p = tmp_path / "params.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_profiles_validate():
    for name in ("default", "toy", "paper"):
        resolve_profile(name, ROOT)


def test_overlay_replaces_the_run_list():
    """train_runs.runs is replaced whole by an overlay, not merged: the toy trains one seed per variant
    while the default gives the claims' four variants three."""
    from hypertasr.config import Params, from_dict

    default = from_dict(Params, resolve_profile("default", ROOT)).train_runs
    toy = from_dict(Params, resolve_profile("toy", ROOT)).train_runs
    assert set(toy.variants) == set(default.variants)
    assert all(toy.seeds(v) == (0,) for v in toy.variants)
    assert all(len(default.seeds(v)) >= 3 for v in ("gnfactor", "gnfactor_hypertasr", "3dda", "3dda_hypertasr"))


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ({"demos__per_task": 0}, "demos.per_task"),
        ({"demos__per_task": -3}, "demos.per_task"),
        ({"keyposes__image_size": 100}, "keyposes.image_size"),
        ({"keyposes__image_size": "big"}, "keyposes.image_size"),
        ({"demos__colour": 1}, "demos.colour"),
        ({"tasks": ["pick_cube", "open_drawer"]}, "tasks[1]"),
        ({"demos__seed_start": 5}, "demos.seed_start"),
        ({"demos__max_move_steps": 5}, "demos.max_move_steps"),
        ({"demos__max_move_steps": 10_000}, "demos.max_move_steps"),
        ({"train_runs__runs": {"gnfactor-0": {"variant": "gnfactor", "seed": 0},
                               "perceiver-0": {"variant": "perceiver", "seed": 0}}}, "train_runs.runs.perceiver-0.variant"),
        ({"train_runs__runs": {"gnfactor-1": {"variant": "gnfactor", "seed": 0}}}, "train_runs.runs.gnfactor-1"),
        ({"train_runs__runs": {"gnfactor-1000": {"variant": "gnfactor", "seed": 1000}}},
         "train_runs.runs.gnfactor-1000.seed"),
        ({"train_runs__runs": {"gnfactor-0": {"variant": "gnfactor", "seed": 0, "lr": 1}}},
         "train_runs.runs.gnfactor-0.lr"),
        ({"report__saliency_seed": 1}, "report.saliency_seed"),
        ({"train__lr": 5.0}, "train.lr"),
        ({"variants__gnfactor": {"optimiser": "lamb"}}, "variants.gnfactor.optimiser"),
        ({"variants__3dda": {"lr": -1.0}}, "variants.3dda.lr"),
        ({"progress_encoder__train__steps": 0}, "progress_encoder.train.steps"),
        ({"backbone__stride": 3}, "backbone.stride"),
        ({"scene_bounds": [0, 0, 0, -1, 1, 1]}, "scene_bounds"),
        ({"model__voxel_size": 10}, "model.voxel_size"),
        ({"model__pointer_radius": -0.1}, "model.pointer_radius"),
        ({"model__pointer_radius": 2.0}, "model.pointer_radius"),
        ({"model__pointer_vertical_weight": -0.5}, "model.pointer_vertical_weight"),
        ({"report__rollout_variant": "perceiver"}, "report.rollout_variant"),
        ({"val__per_task": 0}, "val.per_task"),
        ({"val__seed_start": 10_500_000}, "val.seed_start"),
        ({"val__per_task": 50}, "demos.max_attempts"),
        ({"offline__hit_deg": 0}, "offline.hit_deg"),
        ({"model__voxel_image_size": 96}, "model.voxel_image_size"),
        ({"model__voxel_image_size": 12}, "model.voxel_image_size"),
        ({"model__pc_token_pool": 3}, "model.pc_token_pool"),
        ({"model__pc_token_pool": 0}, "model.pc_token_pool"),
        ({"backbone__crop": 12}, "backbone.crop"),
        ({"backbone__crop": 512}, "backbone.crop"),
    ],
)
def test_bad_params_name_the_key(tmp_path, override, key):
    """What a stage checks before any work: the schema (load_params), then task and variant names
    against their registries (stage.load)."""
    with pytest.raises(ParamsError, match=rf"'{key.replace('[', chr(92) + '[')}'"):
        stage.load(argparse.Namespace(params=_write(tmp_path, **override)))


def test_schema_alone_does_not_know_the_registries(tmp_path):
    """load_params checks the schema only; the names are checked one layer up, by stage.load."""
    params = load_params(_write(tmp_path, tasks=["pick_cube", "open_drawer"], report__saliency_tasks=["pick_cube"]))
    with pytest.raises(ParamsError, match=r"'tasks\[1\]': unknown task 'open_drawer'"):
        stage.check_registries(params)


def test_unknown_top_level_key(tmp_path):
    p = _write(tmp_path)
    data = yaml.safe_load(p.read_text())
    data["trian"] = {}
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ParamsError, match="'trian'"):
        load_params(p)


def test_profile_overlay_unknown_key():
    with pytest.raises(ParamsError, match="'demos.per_tsk'"):
        deep_merge({"demos": {"per_task": 1}}, {"demos": {"per_tsk": 2}})


def test_stage_rejects_bad_input_before_work(tmp_path):
    params = _write(tmp_path, demos__per_task=0)
    out = tmp_path / "existing"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    r = subprocess.run(  # -X importtime lists every module the stage imported, on stderr
        [sys.executable, "-X", "importtime", "stages/demos.py", "--task", "pick_cube", "--params", str(params),
         "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert r.returncode == 2
    assert "demos.per_task" in r.stderr
    assert (out / "keep.txt").read_text() == "precious"
    imported = {line.rsplit("|", 1)[1].strip().split(".")[0]
                for line in r.stderr.splitlines() if line.startswith("import time:")}
    assert "hypertasr" in imported  # the listing works
    assert not imported & {"sapien", "mani_skill", "mplib"}  # no simulator was even imported, let alone started


def test_variant_override_applies():
    from hypertasr.config import Params, from_dict

    params = from_dict(Params, resolve_profile("default", ROOT))
    assert params.train_config("gnfactor").optimizer == "lamb"
    assert params.train_config("3dda").optimizer == "adam"
    assert params.train_config("gnfactor").batch_size == params.train.batch_size  # not overridden: shared
    raw = resolve_profile("default", ROOT)
    assert params.train_config("3dda").steps == raw["variants"]["3dda"]["steps"] != params.train.steps
    assert params.model_config().image_size == params.keyposes.image_size


@pytest.mark.parametrize("profile, voxel, pointcloud", [("default", 128, 256), ("toy", 32, 64), ("paper", 128, 128)])
def test_each_paradigm_reads_its_image_size(profile, voxel, pointcloud):
    """The voxel policy reads the renders at model.voxel_image_size, the point-cloud policy as rendered."""
    from hypertasr.config import Params, from_dict

    params = from_dict(Params, resolve_profile(profile, ROOT))
    assert params.keyposes.image_size == pointcloud
    assert params.model_config("voxel").image_size == params.image_size("voxel") == voxel
    assert params.model_config("pointcloud").image_size == params.image_size("pointcloud") == pointcloud


def test_stage_rejects_task_not_in_params(tmp_path):
    params = _write(tmp_path)
    r = subprocess.run([sys.executable, "stages/keyposes.py", "--task", "open_drawer", "--params", str(params)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "open_drawer" in r.stderr


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "stages").glob("[a-z]*.py")))
def test_stage_help(script):
    r = subprocess.run([sys.executable, f"stages/{script}", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "--params" in r.stdout


def test_invalid_yaml_names_file_line_and_column(tmp_path):
    p = tmp_path / "params.yaml"
    p.write_text("profile: toy\ndemos:\n  per_task: [1, 2\n")
    with pytest.raises(ParamsError, match=r"params file '.*params.yaml' is not valid YAML: line \d+, column \d+"):
        load_params(p)
    r = subprocess.run([sys.executable, "stages/demos.py", "--task", "pick_cube", "--params", str(p)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert "not valid YAML: line" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.sim
def test_corrupt_trajectory_is_one_line_exit_2(tmp_path):
    """A garbage trajectory.h5 stops keyposes@ with one line naming the file; outputs untouched."""
    params = _write(tmp_path)
    demos = tmp_path / "demos"
    demos.mkdir()
    (demos / "trajectory.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + b"garbage" * 10)
    (demos / "episodes.json").write_text('{"task": "pick_cube", "demos": 1, "episodes": [{"episode_id": 0, '
                                         '"seed": 10000000, "variation": 0, "instruction": "x", "steps": 10, '
                                         '"planner_targets": []}], "skipped": []}\n')
    out = tmp_path / "keyposes"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    r = subprocess.run([sys.executable, "stages/keyposes.py", "--task", "pick_cube", "--params", str(params),
                        "--demos", str(demos), "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2, r.stderr[-2000:]
    err = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert len(err) == 1 and "trajectory.h5" in err[0] and "Traceback" not in r.stderr
    assert (out / "keep.txt").read_text() == "precious"


@pytest.mark.sim
def test_out_run_keeps_its_timing_beside_the_output(tmp_path):
    """demos@ with --out (a development recording) writes its timing record beside its output, and
    leaves the pipeline's DVC-tracked runs/timing/stages/ record alone."""
    params = _write(tmp_path, demos__per_task=1)
    tracked = ROOT / "runs" / "timing" / "stages" / "demos@pick_cube.json"
    before = tracked.read_bytes() if tracked.exists() else None
    out = tmp_path / "demos"
    r = subprocess.run([sys.executable, "stages/demos.py", "--task", "pick_cube", "--params", str(params),
                        "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / "episodes.json").is_file()
    record = json.loads((tmp_path / "demos.timing" / "demos@pick_cube.json").read_text())
    assert record["stage"] == "demos@pick_cube" and record["wall_s"] > 0
    assert (tracked.read_bytes() if tracked.exists() else None) == before


def test_paper_profile_keeps_the_papers_iterations():
    """The default profile's per-variant step counts must not leak into the paper profile's."""
    from hypertasr.config import Params, from_dict

    paper = from_dict(Params, resolve_profile("paper", ROOT))
    for v in paper.train_runs.variants:
        assert paper.train_config(v).steps == (200_000 if v.startswith("gnfactor") else 600_000), v
        # GNFactor: batch 1 on one GPU; 3DDA: batch 240 data-parallel over four GPUs
        cfg = paper.train_config(v)
        assert (cfg.batch_size, cfg.world_size) == ((1, 1) if v.startswith("gnfactor") else (240, 4)), v
    assert paper.device == "cuda"
