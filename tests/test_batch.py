"""tools/batch.py end to end: real bpy in subprocesses, tiny scenes, no renders."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "batch.py"
SCENES = ROOT / "samples" / "scenes"
RECORD = "scene-ikea-00000294"  # armchair + side table: the office has armchairs

pytestmark = pytest.mark.blender


def batch(*args, timeout=120):
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def lines(out):
    """The parsed lines of results.jsonl, skipping a truncated one (the resume test writes one)."""
    found = []
    for text in (out / "results.jsonl").read_text().splitlines():
        try:
            found.append(json.loads(text))
        except ValueError:
            pass
    return found


def write_jobs(path, missing):
    jobs = [
        {"scene": str(SCENES / "bedroom" / "scene.json"), "mode": "recommend", "theme": "ncp-001"},
        {"scene": str(SCENES / "office" / "scene.json"), "mode": "recommend",
         "theme": "#69D2E7 #A7DBD8 #E0E4CC #F38630 #FA6900"},
        {"scene": str(SCENES / "office" / "scene.json"), "mode": "example", "record": RECORD},
        {"scene": str(SCENES / "bedroom" / "scene.json"), "mode": "recommend", "theme": "ncp-002", "seed": 3},
    ]
    text = [json.dumps(j) for j in jobs[:2]] + ['{"scene": broken'] + [json.dumps(j) for j in jobs[2:]]
    text.append(json.dumps({"scene": str(missing), "mode": "recommend", "theme": "ncp-001"}))
    path.write_text("\n".join(text) + "\n")


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("batch")
    write_jobs(base / "jobs.jsonl", base / "missing.blend")
    out = base / "out1"
    proc = batch(base / "jobs.jsonl", "--out", out)
    return base, out, proc


def test_job_list_good_and_bad(first_run):
    base, out, proc = first_run
    assert proc.returncode == 1, proc.stderr
    results = lines(out)
    ok = [r for r in results if r["status"] == "ok"]
    failed = [r for r in results if r["status"] == "failed"]
    assert len(ok) == 4 and len(failed) == 2
    assert {r["mode"] for r in ok} == {"recommend", "example"}
    for r in ok:
        assert Path(r["outputs"]["blend"]).is_file()
        assert r["choices"] and r["peak_rss_mb"] > 0 and "load" in r["timings"] and "save" in r["timings"]
        assert all(isinstance(c["image_object"], str) for c in r["choices"].values())
    assert all("energies" in r for r in ok if r["mode"] == "recommend")
    example = next(r for r in ok if r["mode"] == "example")
    assert set(example["choices"]) == {"Office chair 1", "Office chair 2"}
    messages = " | ".join(r["error"] for r in failed)
    assert "line 3" in messages and "broken job line" in messages
    assert "no such scene file" in messages and "missing.blend" in messages
    assert "scenes/min" in proc.stderr and "left" in proc.stderr
    assert not list(out.glob(".*tmp*"))


def test_rerun_skips_and_tolerates_a_truncated_line(first_run):
    base, out, _ = first_run
    path = out / "results.jsonl"
    before = path.read_text()
    with open(path, "a") as f:  # a writer killed mid-line
        f.write('{"key": "deadbeef", "status": "o')
    proc = batch(base / "jobs.jsonl", "--out", out)
    assert proc.returncode == 1
    lines_text = path.read_text()
    assert "4 of 6 jobs already done: skipped" in proc.stderr
    new = [json.loads(x) for x in lines_text[len(before):].splitlines()[1:] if x.strip()]
    assert len(new) == 2 and all(r["status"] == "failed" for r in new)  # only the bad jobs again
    assert lines_text.endswith("\n")


def test_samples_two_schemes(tmp_path):
    out = tmp_path / "out"
    proc = batch(SCENES / "bedroom" / "scene.json", "--mode", "recommend", "--theme", "ncp-003",
                 "--samples", "2", "--render", "--resolution", "32", "32", "--render-samples", "2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    results = lines(out)
    assert [r["scheme"] for r in results] == [0, 1]
    assert len({r["key"] for r in results}) == 2
    assert results[0]["energy"] <= results[1]["energy"]
    assert all(Path(r["outputs"]["blend"]).is_file() for r in results)
    assert all(Path(r["outputs"]["render"]).is_file() and "render" in r["timings"] for r in results)


def test_unwritable_out_is_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = batch(SCENES / "bedroom" / "scene.json", "--theme", "ncp-001", "--out", blocker / "out")
    assert proc.returncode == 2
    assert "error: the output folder" in proc.stderr and "not writable" in proc.stderr


def test_bad_arguments_exit_2(tmp_path):
    proc = batch(SCENES / "bedroom" / "scene.json", "--samples", "0", "--out", tmp_path)
    assert proc.returncode == 2 and "error:" in proc.stderr


def test_two_workers_same_ok_keys(first_run):
    base, out1, _ = first_run
    out2 = base / "out2"
    proc = batch(base / "jobs.jsonl", "--out", out2, "--jobs", "2")
    assert proc.returncode == 1, proc.stderr
    ok1 = {r["key"] for r in lines(out1) if r["status"] == "ok"}
    results = lines(out2)
    assert {r["key"] for r in results if r["status"] == "ok"} == ok1
    assert len({r["worker"] for r in results}) == 2
    assert os.path.getsize(out2 / "results.jsonl") > 0
