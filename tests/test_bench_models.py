"""make bench's model benchmark end to end on the toy sizes: it times each variant in its own
process and its report counts the runs train_runs lists per variant."""

import yaml

from hypertasr.bench.models import format_report, run_bench
from hypertasr.profiles import resolve_profile


def test_bench_models_reports_runs_per_variant(tmp_path, monkeypatch):
    data = resolve_profile("toy")
    data["train_runs"]["runs"]["gnfactor-1"] = {"variant": "gnfactor", "seed": 1}
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(data))
    monkeypatch.chdir(tmp_path)  # no data/ here: the synthetic contract batch
    res = run_bench(repeats=1, threads=1, params_path=params, warmup=0, variants=["gnfactor", "3dda"])
    assert not res["errors"], res["errors"]
    assert res["runs"]["gnfactor"] == 2 and res["runs"]["3dda"] == 1
    text = format_report(res)
    assert "runs=11" in text and "synthetic" in text
    assert set(res["rows"]) == {"gnfactor", "3dda"} and all(r.s_per_step > 0 for r in res["rows"].values())
