"""Presets and batch rendering: real clips, real renders, a real Dask LocalCluster."""

import json
import os
import shutil
import threading

import pytest

from tests._render_data import SAMPLE, sample_frames, write_clip
from tssw import batch, presets
from tssw.cli import main
from tssw.video import open_video

FACE = os.path.join(os.path.dirname(__file__), "..", "resources", "landmarks", "image_0002.png")


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    """Two real clips (the sample and a 40-frame re-encoded excerpt) and a broken one."""
    d = tmp_path_factory.mktemp("clips")
    shutil.copy(SAMPLE, d / "grid.mpg")
    write_clip(d / "short.mp4", sample_frames(40))
    (d / "broken.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + os.urandom(4000))
    return d


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    old = os.environ.get("TSSW_CACHE")
    os.environ["TSSW_CACHE"] = str(tmp_path_factory.mktemp("lmcache"))  # workers inherit it
    yield
    if old is None:
        del os.environ["TSSW_CACHE"]
    else:
        os.environ["TSSW_CACHE"] = old


def _preset(mode="expression", **doc):
    return presets.from_dict({"format": "tssw-preset", "version": 1, "mode": mode, **doc})


def test_preset_round_trip_keeps_files_beside_it_relative(tmp_path):
    folder = tmp_path / "look"
    folder.mkdir()
    shutil.copy(FACE, folder / "face.png")
    p = _preset("makeup", name="studio", params={"template": str(folder / "face.png")}, beta=5)
    presets.save(p, folder / "studio.json")
    data = json.loads((folder / "studio.json").read_text())
    assert data["params"]["template"] == "face.png" and data["beta"] == 5.0
    assert "method" not in data and "alpha" not in data  # unset: the engine's defaults
    moved = shutil.move(str(folder), str(tmp_path / "elsewhere"))
    back = presets.load(os.path.join(moved, "studio.json"))
    assert back.params["template"] == os.path.join(moved, "face.png")
    assert back.render_kwargs() == {"mode": "makeup", "params": back.params, "beta": 5.0}


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"mode": "expression", "params": {"c": 4}}, "c must be in (0.0, 3.0]"),
        ({"mode": "expression", "params": {"cc": 1}}, "expression has no parameter cc"),
        ({"mode": "expresion"}, "mode: Input should be"),
        ({"mode": "expression", "beta": -1}, "beta must be in (0, 1000], got -1"),
        ({"mode": "expression", "method": "warp9"}, "method must be one of"),
        ({"mode": "makeup", "params": {"template": "gone.png"}}, "template photo not found"),
        ({"mode": "expression", "version": 2}, "newer than this TSSW reads"),
        ({"mode": "expression", "colour": 1}, "colour: Extra inputs are not permitted"),
    ],
)
def test_preset_refused_whole_with_one_line(tmp_path, doc, message):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"format": "tssw-preset", "version": 1, **doc}))
    with pytest.raises(presets.PresetError) as err:
        presets.load(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_preset_size_and_syntax_limits(tmp_path):
    big = tmp_path / "big.json"
    big.write_text(" " * (presets.MAX_BYTES + 1))
    with pytest.raises(presets.PresetError, match="too large"):
        presets.load(big)
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "tssw-preset",')
    with pytest.raises(presets.PresetError, match="not valid JSON"):
        presets.load(bad)


def test_plan_folders_globs_and_job_list_overrides(clips, tmp_path):
    look = _preset(params={"c": 1.3})
    jobs = batch.plan([str(clips), str(clips / "*.mpg")], tmp_path / "out", look,
                      template="{stem}-{index}.mp4")  # fmt: skip
    assert [os.path.basename(j.output) for j in jobs] == [
        "broken-1.mp4", "grid-2.mp4", "short-3.mp4", "grid-4.mp4"]  # fmt: skip
    rows = "input,range,c,track,output\ngrid.mpg,0:10,1.8,,\nshort.mp4,,,0,custom.mp4\n"
    (clips / "jobs.csv").write_text(rows)
    a, b = batch.plan([str(clips / "jobs.csv")], tmp_path / "out", look, frame_range="0:5")
    assert a.input == str(clips / "grid.mpg") and a.frame_range == "0:10"
    assert a.look["params"] == {"c": 1.8} and b.look["params"] == {"c": 1.3}
    assert b.frame_range == "0:5" and b.track == 0
    assert b.output == str(tmp_path / "out" / "custom.mp4")
    (clips / "bad.csv").write_text("input,cee\ngrid.mpg,2\n")
    for inputs, message in [
        ([str(clips / "bad.csv")], "unknown column or key cee"),
        ([str(clips / "nope.mp4")], "no such file or folder"),
        ([str(clips / "*.avi")], "matches no video"),
        ([str(clips / "grid.mpg"), str(clips / "grid.mpg")], "would both write"),
    ]:
        with pytest.raises(batch.BatchError, match=message):
            batch.plan(inputs, tmp_path / "out", look)
    with pytest.raises(batch.BatchError, match="unknown field"):
        batch.plan([str(clips / "grid.mpg")], tmp_path, look, template="{title}.mp4")


def _frames(path):
    with open_video(path) as r:
        return r.info.frame_count


def test_dask_local_cluster_renders_records_failure_and_resumes(clips, tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "out"
    inputs = [str(clips / n) for n in ("grid.mpg", "short.mp4", "broken.mp4")]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        args = ["batch", *inputs, "-o", str(out), "--mode", "expression", "--c", "1.5",
                "--range", "0:12", "--scheduler", cluster.scheduler_address]  # fmt: skip
        assert main(args) == 1  # one clip failed
        report = json.loads((out / "batch-report.json").read_text())
        by_name = {os.path.basename(e["input"]): e for e in report["clips"]}
        for name in ("grid", "short"):
            e = by_name[name + (".mpg" if name == "grid" else ".mp4")]
            assert e["status"] == "done" and e["frames"] == 12 and e["faces"] == 12
            assert e["worker"].startswith("tcp://") and e["seconds"] > 0 and e["fps"] > 0
            assert _frames(out / f"{name}_expression.mp4") == 12
        broken = by_name["broken.mp4"]
        assert broken["status"] == "failed" and broken["reason"] and "\n" not in broken["reason"]
        assert report["summary"] == {"done": 2, "skipped": 0, "failed": 1, "cancelled": 0}
        assert sorted(os.listdir(out)) == ["batch-report.json", "grid_expression.mp4",
                                           "short_expression.mp4"]  # fmt: skip
        stamp = os.stat(out / "grid_expression.mp4").st_mtime_ns
        # a rerun skips the finished clips (the broken one is tried again and fails again)
        assert main(args) == 1
        again = json.loads((out / "batch-report.json").read_text())
        assert [e["status"] for e in again["clips"]] == ["skipped", "skipped", "failed"]
        assert os.stat(out / "grid_expression.mp4").st_mtime_ns == stamp
        # a path the workers cannot see is named with the worker
        job = batch.Job(0, str(tmp_path / "nowhere.mp4"), str(out / "x.mp4"),
                        presets.to_dict(_preset()))  # fmt: skip
        rep = batch.run_batch([job], out, batch.DaskExecutor(cluster.scheduler_address))
        reason = rep["clips"][0]["reason"]
        assert reason.startswith("worker tcp://") and "cannot see the input file" in reason
    assert "2 done, 0 skipped, 1 failed" in capsys.readouterr().out


def test_local_pool_cancel_leaves_no_partial_output(clips, tmp_path):
    out = tmp_path / "out"
    jobs = batch.plan([str(clips / "grid.mpg"), str(clips / "short.mp4")], out, _preset())
    cancel = threading.Event()

    def on_event(ev):
        if ev[0] == "frames" and ev[2] >= 3:
            cancel.set()  # stop as soon as a clip is rendering

    rep = batch.run_batch(jobs, out, batch.LocalPool(1), on_event=on_event, cancel=cancel)
    assert [e["status"] for e in rep["clips"]] == ["cancelled", "cancelled"]
    assert os.listdir(out) == ["batch-report.json"]


def test_render_with_preset_file(tmp_path):
    preset = tmp_path / "look.json"
    presets.save(_preset(params={"c": 1.6}, method="mba"), preset)
    out = tmp_path / "o.mp4"
    rc = main(["render", str(SAMPLE), "-o", str(out), "--preset", str(preset), "--range", "0:8"])
    assert rc == 0 and _frames(out) == 8
    assert main(["render", str(SAMPLE), "-o", str(out), "--range", "0:8"]) == 1  # no look


def _shots_clip(path):
    """Four 30-frame shots (the sample, then with red and blue swapped, ...) with audio."""
    from tssw.video import VideoWriter

    f = sample_frames()
    shots = [f[0:30], f[20:50], f[40:70], f[10:40]]
    frames = [x[..., ::-1].copy() if k % 2 else x for k, s in enumerate(shots) for x in s]
    h, w = frames[0].shape[:2]
    with VideoWriter(path, w, h, 25, crf=16, preset="ultrafast", audio_source=str(SAMPLE)) as wr:
        for x in frames:
            wr.write(x)
    return path


def _decoded(path):
    import av
    import numpy as np

    with av.open(str(path)) as c:
        frames = [(float(f.pts * f.time_base), f.to_ndarray(format="bgr24").astype(np.int16))
                  for f in c.decode(c.streams.video[0])]  # fmt: skip
    with av.open(str(path)) as c:
        audio = [(p.pts, p.dts, bytes(p)) for p in c.demux(c.streams.audio[0]) if p.size]
    return [t for t, _ in frames], [f for _, f in frames], audio


def test_split_at_cuts_joins_without_seam(tmp_path):
    import dataclasses

    import numpy as np

    from tssw.chunks import find_cuts
    from tssw.landmarks.io import save_json
    from tssw.pipeline import clip_landmarks, render

    clip = _shots_clip(tmp_path / "shots.mp4")
    assert find_cuts(clip, 0, 120) == [30, 60, 90]
    render(clip, tmp_path / "one.mp4", "expression", {"c": 1.5})
    jobs = batch.plan([str(clip)], tmp_path / "out", _preset(params={"c": 1.5}))
    seq = clip_landmarks(clip)
    seq.cuts = []  # a landmarks file without the tracker's cuts: the clip is searched
    save_json(seq, str(tmp_path / "no-cuts.json"))
    searched = dataclasses.replace(jobs[0], landmarks=str(tmp_path / "no-cuts.json"),
                                   output=str(tmp_path / "out2" / "searched.mp4"))  # fmt: skip
    with batch.LocalPool(2) as pool:
        rep = batch.run_batch(jobs, tmp_path / "out", pool, split=2, min_chunk=25)
        rep2 = batch.run_batch([searched], tmp_path / "out2", pool, split=2, min_chunk=25)
    entry = rep["clips"][0]
    assert entry["status"] == "done" and entry["chunks"] == 2 and entry["frames"] == 120
    # the tracker's cuts (in the landmarks) are used, with no second search of the clip
    assert (entry["cuts"], entry["cuts_from"]) == (3, "landmarks")
    e2 = rep2["clips"][0]
    assert (e2["status"], e2["frames"], e2["cuts"], e2["cuts_from"]) == ("done", 120, 3, "search")
    assert sorted(os.listdir(tmp_path / "out2")) == ["batch-report.json", "searched.mp4"]
    assert sorted(os.listdir(tmp_path / "out")) == ["batch-report.json", "shots_expression.mp4"]
    ts1, one, audio1 = _decoded(tmp_path / "one.mp4")
    ts2, joined, audio2 = _decoded(jobs[0].output)
    _, source, _ = _decoded(clip)
    assert ts1 == ts2 and len(joined) == 120 and audio1 == audio2 and audio1
    # the change the render adds between neighbouring frames: no larger at the join (60,
    # the cut nearest the middle) than anywhere else
    added = [abs(np.abs(joined[t] - joined[t - 1]).mean() - np.abs(source[t] - source[t - 1]).mean())
             for t in range(1, 120)]  # fmt: skip
    assert added[59] <= max(added[:59] + added[60:])


def test_split_of_an_mp2_source_carries_its_audio_as_one_piece(tmp_path):
    """MP2 audio (MPEG-1 sources) is re-encoded to AAC: beside the chunks, once."""
    import av

    shots = _shots_clip(tmp_path / "shots.mp4")
    clip = tmp_path / "shots_mp2.mkv"  # the same video, the sample's own MP2 audio
    with av.open(str(shots)) as v, av.open(str(SAMPLE)) as a, \
            av.open(str(clip), "w", format="matroska") as out:  # fmt: skip
        pairs = [(src, stream, out.add_stream_from_template(stream))
                 for src, stream in ((v, v.streams.video[0]), (a, a.streams.audio[0]))]  # fmt: skip
        for src, stream, dst in pairs:  # every stream added before the first packet
            for p in src.demux(stream):
                if p.size:
                    p.stream = dst
                    out.mux(p)
    from tssw.pipeline import render

    render(clip, tmp_path / "one.mp4", "expression", {"c": 1.5})
    jobs = batch.plan([str(clip)], tmp_path / "out", _preset(params={"c": 1.5}))
    with batch.LocalPool(2) as pool:
        rep = batch.run_batch(jobs, tmp_path / "out", pool, split=2, min_chunk=25)
    assert (rep["clips"][0]["status"], rep["clips"][0]["chunks"]) == ("done", 2)
    ts1, _, audio1 = _decoded(tmp_path / "one.mp4")
    ts2, _, audio2 = _decoded(jobs[0].output)
    assert ts1 == ts2 and audio1 == audio2 and len(audio1) > 100  # (pts, dts, bytes) each
    assert sorted(os.listdir(tmp_path / "out")) == ["batch-report.json", "shots_mp2_expression.mp4"]


def test_sigterm_stops_the_batch_cleanly(clips, tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from tssw.cli import main; sys.exit(main())", "batch", str(clips / "grid.mpg"), "-o", str(out),
           "--mode", "expression", "--workers", "1"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    # the render has started once its temporary output exists
    while not (out.is_dir() and any(p.name.endswith(".part") for p in out.iterdir())):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr  # SIGTERM, as for every tssw command
    assert sorted(os.listdir(out)) == ["batch-report.json"]  # nothing half-written
    report = json.loads((out / "batch-report.json").read_text())
    assert report["clips"][0]["status"] == "cancelled"
    assert "0 done" in stdout and "stopping" in stderr


_HEAP_PROBE = """
import resource, sys
import numpy as np
from tssw.video.buffers import return_large_buffers
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
def frames():  # a frame's buffers (under the writer's 1 MiB mmap threshold) made and freed
    f0 = faults()
    for _ in range(100):
        a = np.ones((288, 360), np.float64)
        b = a * 2.0
        del a, b
    return faults() - f0
return_large_buffers()  # as the video writer does in every render
frames()
before = frames()
from tssw.batch_executors import worker_setup
worker_setup(1)
frames()
print(before, frames())
"""


@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="glibc/Linux malloc")
def test_worker_setup_keeps_frame_buffers_in_the_heap_under_dasks_trim_threshold():
    # Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536: without worker_setup
    # every frame's freed buffers were given back and paged in again (220,000 page faults
    # for 8 GRID clips against 500 in a pool worker). glibc's default (128 KiB, fixed once
    # the writer pins the mmap threshold) does the same to a process that freed nothing
    # large before its first render.
    import subprocess
    import sys

    import dask
    import distributed  # noqa: F401  (its config holds the nanny's environment)

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    nanny = dask.config.get("distributed.nanny.pre-spawn-environ", {})
    env = dict(os.environ, PYTHONPATH=root, MALLOC_TRIM_THRESHOLD_="65536")
    env.update({k: str(v) for k, v in nanny.items()})
    out = subprocess.run([sys.executable, "-c", _HEAP_PROBE], env=env, capture_output=True,
                         text=True, check=True, timeout=60).stdout  # fmt: skip
    before, after = (int(v) for v in out.split())
    assert before > 10_000  # 100 frames: two 830 KB buffers paged in each time
    assert after < before / 20


def _threads_while_coding(path, frames) -> int:
    """Most threads this process had while decoding ``path`` and encoding its frames."""
    from tssw.video import VideoWriter

    most = 0
    with open_video(str(path)) as r, VideoWriter(str(path) + ".out.mp4", r.info.width,
                                                 r.info.height, r.info.fps, threaded=False,
                                                 overwrite=True) as w:  # fmt: skip
        for _, f in r.frames(0, frames):
            w.write(f)
            most = max(most, len(os.listdir("/proc/self/task")))
    return most


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="counts threads in /proc")
def test_codec_threads_of_a_worker_reach_the_decoder_and_encoder(tmp_path):
    from tssw.batch_executors import worker_setup
    from tssw.video.codec_threads import codec_threads, set_codec_threads

    video = shutil.copy(SAMPLE, tmp_path / "clip.mpg")
    idle = len(os.listdir("/proc/self/task"))
    try:
        set_codec_threads(1)
        one = _threads_while_coding(video, 40)
        # a worker with one core's share gets one codec thread, one with every core the
        # codecs' own pools (as a one-piece tssw render has)
        worker_setup(1)
        assert codec_threads() == 1
        worker_setup(os.cpu_count() or 1)
        assert codec_threads() is None
        own = _threads_while_coding(video, 40)
    finally:
        set_codec_threads(None)
        import cv2

        cv2.setNumThreads(os.cpu_count() or 1)
    assert one <= idle + 1  # the decode-ahead thread at most: no codec thread pools
    if (os.cpu_count() or 1) > 1:
        assert own >= idle + 3  # x264's and the decoder's own pools
    with pytest.raises(ValueError, match="1 or more"):
        set_codec_threads(0)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs 2 cores to share")
def test_pool_workers_share_the_cores_among_the_clips_that_run_at_once(clips, tmp_path):
    cores = os.cpu_count()
    look = _preset(params={"c": 1.5})
    with batch.LocalPool(2) as pool:
        one = batch.run_batch(batch.plan([str(clips / "short.mp4")], tmp_path / "a", look,
                                         frame_range="0:8"), tmp_path / "a", pool)  # fmt: skip
        two = batch.run_batch(batch.plan([str(clips / "short.mp4"), str(SAMPLE)],
                                         tmp_path / "b", look, frame_range="0:8"),
                              tmp_path / "b", pool)  # fmt: skip
    # one clip on a 2-worker pool has every core (the codecs' own pools, as tssw render)
    assert [c["status"] for c in one["clips"] + two["clips"]] == ["done"] * 3
    assert one["clips"][0]["threads"] == {"opencv": cores, "codecs": "auto"}
    # two at once: half the cores each, one codec thread each on a 2-core machine
    for c in two["clips"]:
        assert c["threads"] == {"opencv": cores // 2, "codecs": cores // 2}


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs 2 CPUs and affinity")  # fmt: skip
def test_a_pool_counts_the_cpus_the_process_may_run_on():
    # taskset, a container's or a render farm's cpuset: not every core of the machine
    from tssw.batch_executors import LocalPool, usable_cores

    every = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(every)})
        assert usable_cores() == 1
        pool = LocalPool()
        assert (pool.workers, pool.cv_threads) == (1, 1)
    finally:
        os.sched_setaffinity(0, every)
    assert usable_cores() == len(every) and LocalPool().workers == len(every)
