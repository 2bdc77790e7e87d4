"""fcol_batch end to end: real bpy in subprocesses, tiny scenes, no renders; its results file, lock and workers."""

import json
import multiprocessing
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "cli" / "run.py"
SCENES = ROOT / "samples" / "scenes"
RECORD = "scene-ikea-00000294"  # armchair + side table: the office has armchairs

pytestmark = pytest.mark.blender


def batch(*args, timeout=180):
    return subprocess.run([sys.executable, str(RUN), "fcol_batch", *map(str, args)], capture_output=True, text=True,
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


def summary_lines(proc) -> list:
    """The run's summary lines, up to their timing (which varies)."""
    return [line.split(" in ")[0] for line in proc.stderr.splitlines() if line.startswith("[batch] ")
            and "scheme(s) of" in line]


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
    assert "no such file" in messages and "missing.blend" in messages
    assert "Traceback" not in proc.stderr
    assert "scenes/min" in proc.stderr and "left" in proc.stderr
    assert not list(out.glob(".*tmp*")) and not list(out.glob(".*partial*"))
    # a broken line is named by where it is, not as a scene called None
    assert "jobs.jsonl line 3: failed: " in proc.stderr and " None " not in proc.stderr
    assert ".tmp" not in proc.stderr and ".partial" not in proc.stderr  # Blender's "Saved ..." lines name the file
    assert summary_lines(proc) == ["[batch] 6 scheme(s) of 6 job(s): done 4, skipped 0 as already done, failed 2, "
                                   "rendered 0"]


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
    # nothing was colorized: no rate (two failed lines in no time are not thousands of scenes a minute)
    assert "scenes/min" not in proc.stderr
    assert summary_lines(proc) == ["[batch] 6 scheme(s) of 6 job(s): done 0, skipped 4 as already done, failed 2, "
                                   "rendered 0"]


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
    for bad in (["--samples", "0"], ["--resolution", "0", "0"], ["--seed", "abc"], ["--jobs", "-1"],
                ["--box", "0", "0", "0", "5"]):
        proc = batch(SCENES / "bedroom" / "scene.json", *bad, "--out", tmp_path)
        # One error line; Blender 5.x logs its start to stderr before it ("00:00.016  color_management | ...").
        ours = [line for line in proc.stderr.splitlines() if not re.match(r"\d\d:\d\d\.\d+ ", line)]
        assert proc.returncode == 2 and ours[0].startswith("error:"), proc.stderr
        assert len([line for line in proc.stderr.splitlines() if line.lower().startswith("error:")
                    and "memory" not in line]) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "results.jsonl").exists()


def test_box_and_confirm_outside_photo_mode_are_refused_and_change_nothing(tmp_path):
    for given in (["--box", "1", "2", "30", "40"], ["--confirm"]):
        out = tmp_path / "out"
        proc = batch(SCENES / "bedroom" / "scene.json", "--theme", "ncp-001", *given, "--out", out)
        errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
        assert proc.returncode == 2 and len(errors) == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert errors[0].startswith(f"error: {given[0]} apply only with photos"), errors
        assert not out.exists()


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


def test_bad_values_in_a_job_list_fail_their_job_with_a_clear_message(tmp_path):
    bedroom = str(SCENES / "bedroom" / "scene.json")
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps(j) + "\n" for j in [
        {"scene": bedroom, "theme": "ncp-001", "samples": -1},
        {"scene": bedroom, "theme": "ncp-001", "seed": "abc"},
        {"scene": bedroom, "theme": "#264653 #2A9D8F #E9C46A"},
        {"scene": bedroom, "theme": "ncp-001", "mode": "paint"},
        {"scene": bedroom, "theme": "ncp-001", "seeds": 2},
    ]))
    for _ in range(2):  # a rerun does not take them for done
        proc = batch(jobs, "--out", tmp_path / "out")
        assert proc.returncode == 1, proc.stderr[-2000:]
        assert "already done: skipped" not in proc.stderr and "Traceback" not in proc.stderr
        assert "skipped 0 as already done, failed 5" in proc.stderr
    results = lines(tmp_path / "out")
    assert len(results) == 10 and all(r["status"] == "failed" for r in results)
    errors = [r["error"] for r in results[:5]]
    assert "line 1: samples must be a whole number of at least 1, got -1" in errors[0]
    assert "line 2: the seed must be a whole number of at least 0, got 'abc'" in errors[1]
    assert "line 3" in errors[2] and "5 hex colours, got 3" in errors[2]
    assert "unknown mode 'paint'" in errors[3]
    assert "unknown field(s) seeds" in errors[4]


def test_random_seed_and_colour_space_are_the_actions_options(tmp_path):
    office = str(SCENES / "office" / "scene.json")
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps({"scene": office, "mode": "example", "record": RECORD, **extra}) + "\n"
                            for extra in ({}, {"randomize": True, "seed": 4}, {"color_space": "rgb"})))
    proc = batch(jobs, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr[-2000:]
    nearest, random, rgb = lines(tmp_path / "out")
    assert len({nearest["key"], random["key"], rgb["key"]}) == 3
    assert (random["randomize"], random["seed"], rgb["color_space"]) == (True, 4, "rgb")
    assert random["choices"] != nearest["choices"]  # a random pick among the top 10, not the nearest
    assert rgb["palette_distance"] != nearest["palette_distance"]


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().split(")")[-1].split()[0] != "Z"  # a zombie has ended
    except OSError:
        return not stat.parent.parent.is_dir()  # no /proc: trust kill(0)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="kills the batch with SIGKILL")
def test_killing_the_batch_ends_its_workers_and_a_rerun_records_every_key_once(tmp_path):
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text("".join(json.dumps({"scene": str(SCENES / room / "scene.json"), "theme": f"ncp-{t:03d}"}) + "\n"
                            for room in ("bedroom", "office", "living_room") for t in range(1, 11)))
    out = tmp_path / "out"
    parent = subprocess.Popen([sys.executable, str(RUN), "fcol_batch", str(jobs), "--out", str(out), "--jobs", "2"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    deadline = time.monotonic() + 150
    workers = set()
    while len(workers) < 2 and time.monotonic() < deadline and parent.poll() is None:
        time.sleep(0.2)
        workers = {r["worker"] for r in lines(out)} if (out / "results.jsonl").exists() else set()
    assert len(workers) == 2 and parent.poll() is None, "both workers should have recorded a scene by now"
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 15
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers), "the workers outlived the batch"
    done_before = len(lines(out))
    assert done_before < 30

    proc = batch(jobs, "--out", out, "--jobs", "2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = lines(out)
    keys = [r["key"] for r in results if r["status"] == "ok"]
    assert len(keys) == len(set(keys)) == 30  # every key once, none twice


def _append_all(folder, portable, keys, worker):
    from furniture_colorizer.cli.results import ResultsFile

    results = ResultsFile(folder, portable_lock=portable)
    for key in keys:
        results.append({"key": key, "status": "ok", "worker": worker, "pad": "x" * 2000})


@pytest.mark.parametrize("portable", [False, True], ids=["system lock", "exclusive lock file"])
def test_four_processes_appending_the_same_keys_record_each_once(tmp_path, portable):
    try:
        context = multiprocessing.get_context("fork")
    except ValueError:
        pytest.skip("needs fork to share the loaded package with the children")
    keys = [f"k{i}" for i in range(60)]
    procs = [context.Process(target=_append_all, args=(tmp_path, portable, keys, w)) for w in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert all(p.exitcode == 0 for p in procs)
    text = (tmp_path / "results.jsonl").read_text()
    records = [json.loads(line) for line in text.splitlines()]  # every line whole
    assert sorted(r["key"] for r in records) == sorted(keys)
    assert not (tmp_path / "results.jsonl.lock").exists() or not portable  # the lock file goes with its holder


def test_a_stale_exclusive_lock_file_of_a_dead_process_is_broken(tmp_path):
    from furniture_colorizer.cli.filelock import FileLock

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (tmp_path / "lock").write_text(dead.stdout.strip())
    start = time.monotonic()
    with FileLock(tmp_path / "lock", portable=True):
        assert (tmp_path / "lock").read_text() == str(os.getpid())
    assert time.monotonic() - start < 5 and not (tmp_path / "lock").exists()


def test_a_worker_ends_when_the_pipe_from_its_parent_closes():
    code = ("import importlib.util, sys, time\n"
            f"spec = importlib.util.spec_from_file_location('process', {str(ROOT / 'cli' / 'process.py')!r})\n"
            "process = importlib.util.module_from_spec(spec); spec.loader.exec_module(process)\n"
            "process.end_with_parent(); print('watching', flush=True); time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "watching"
    start = time.monotonic()
    child.stdin.close()  # what the system does to the pipe when the parent dies
    assert child.wait(timeout=10) == 3 and time.monotonic() - start < 5


def test_peak_memory_is_measured():
    from furniture_colorizer.cli.process import peak_rss_mb

    assert 5 < peak_rss_mb() < 100_000


SMALL_RENDERS = ("--resolution", "32", "24", "--render-samples", "1")  # the README's runs, with tiny renders


def test_the_readmes_two_batch_commands_leave_the_bedrooms_best_scheme_rendered(tmp_path):
    out = tmp_path / "batch"
    first = batch(SCENES, "--mode", "recommend", "--theme", "ncp-001", "--out", out)
    assert first.returncode == 0, first.stderr[-2000:]
    first_keys = len(lines(out))  # every sample scene, the apartment too
    bedroom = next(r for r in lines(out) if r["scene"].endswith("bedroom/scene.json"))
    assert "render" not in bedroom["outputs"]
    second = batch(ROOT / "samples" / "batch" / "jobs.jsonl", "--out", out, "--render", "--jobs", "2", *SMALL_RENDERS,
                   timeout=400)
    assert second.returncode == 0, second.stderr[-3000:]
    # jobs.jsonl's first line asks for the bedroom's top 2 under ncp-001: its best is the first run's key
    again = [r for r in lines(out) if r["key"] == bedroom["key"]]
    assert [r["status"] for r in again] == ["ok", "ok"] and Path(again[1]["outputs"]["render"]).is_file()
    assert "1 job(s) done before without a render: done again, with the render" in second.stderr
    assert summary_lines(second) == ["[batch] 5 scheme(s) of 4 job(s): done 5 (1 done before without a render), "
                                     "skipped 0 as already done, failed 0, rendered 5"]
    assert ".tmp" not in second.stderr and ".partial" not in second.stderr and "fcol-label-views" not in second.stderr
    assert not list(out.glob(".*partial*"))
    third = batch(ROOT / "samples" / "batch" / "jobs.jsonl", "--out", out, "--render", "--json", *SMALL_RENDERS)
    assert third.returncode == 0, third.stderr[-2000:]
    assert summary_lines(third) == ["[batch] 5 scheme(s) of 4 job(s): done 0, skipped 5 as already done, failed 0, "
                                    "rendered 0"]
    assert "scenes/min" not in third.stderr  # nothing done, no rate
    summary = json.loads(third.stdout)
    assert (summary["done"], summary["skipped"], summary["rendered"], summary["scenes_per_min"]) == (0, 5, 0, None)
    keys = [r["key"] for r in lines(out) if r["status"] == "ok"]
    assert len(keys) == first_keys + 5 and keys.count(bedroom["key"]) == 2  # the first run's, the second's 5


def test_a_job_lists_box_and_confirm_reach_the_photo_and_bad_ones_fail_their_job(tmp_path):
    room, photo = str(ROOT / "samples" / "room" / "room.json"), str(ROOT / "docs" / "images" / "colorize_sofa.png")
    jobs = tmp_path / "jobs.jsonl"
    entries = [{"scene": room, "mode": "photo", "photo": photo},
               {"scene": room, "mode": "photo", "photo": photo, "confirm": True},
               {"scene": room, "mode": "photo", "photo": photo, "box": [10, 30, 210, 150]},
               {"scene": room, "mode": "photo", "photo": photo, "box": [200, 0, 100, 50]},
               {"scene": room, "mode": "photo", "photo": photo, "box": [1, 2, 3]},
               {"scene": room, "mode": "photo", "photo": photo, "confirm": "yes"}]
    jobs.write_text("".join(json.dumps(e) + "\n" for e in entries))
    proc = batch(jobs, "--out", tmp_path / "out", timeout=400)
    assert proc.returncode == 1, proc.stderr[-3000:]
    plain, confirmed, boxed, outside, short, wordy = lines(tmp_path / "out")
    assert len({r["key"] for r in (plain, confirmed, boxed)}) == 3
    assert [r["status"] for r in (plain, confirmed, boxed)] == ["ok"] * 3
    assert confirmed["confirm"] is True and confirmed["result"]["data"]["confirmed"] is True
    # the objects whose outline fits the sofa's photo poorly are skipped, unless confirmed
    skipped = {n["objects"][0] for n in plain["result"]["notices"] if n["kind"] == "skipped" and "poorly" in n["text"]}
    assert skipped and skipped <= set(confirmed["choices"]) and not skipped & set(plain["choices"])
    assert any(n["kind"] == "low_confidence" for n in confirmed["result"]["notices"])
    assert boxed["box"] == [10, 30, 210, 150] and boxed["result"]["data"]["box"] == [10, 30, 220, 180]
    assert outside["status"] == "failed" and "reaches outside the 240x200 photo" in outside["error"]
    assert short["status"] == "failed" and "line 5: box must be [X, Y, W, H]" in short["error"]
    assert wordy["status"] == "failed" and "line 6: confirm must be true or false, got 'yes'" in wordy["error"]
