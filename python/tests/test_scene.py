"""Scenes from Python against `bondlab run` on the same scene, and a clean stop on Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import bondlab

# A small brick (resolution 4), bonded, through tt2: a few seconds.
SCENE = textwrap.dedent(
    """\
    name = "py-small"

    [genesis]
    resolution = 4.0

    [output]
    history_every = 100
    vtk = false

    [[steps]]
    kind = "genesis"
    state = "iso"

    [[steps]]
    kind = "bond"
    from = "iso"
    variants = [{ tag = "S0", soft = 0.0, cut = 1.0 }]

    [[steps]]
    kind = "lab"
    test = "tt2"
    from = "bonded-S0"
    """
)


def test_scene_matches_cli_bit_for_bit(cli, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SCENE)
    cli("run", path, "--out", tmp_path / "cli", "--threads", "2")
    events = []
    r = bondlab.run(path, out=tmp_path / "py", threads=1, progress=lambda k, d: events.append(k))
    # Same states, same history, same lab run: bytes and numbers (threads do not matter).
    assert [s["name"] for s in r.states] == ["iso", "bonded-S0"]
    assert set(r.checkpoints) == {"iso", "bonded-S0"}
    for name, p in r.checkpoints.items():
        assert os.path.exists(p) and p.endswith(f"{name}.ckpt")
    for f in ["history.csv", "tt2-S0/history.csv"]:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    cli_summary = json.loads((tmp_path / "cli" / "tt2-S0" / "summary.json").read_text())
    (lab,) = r.lab
    for k, v in cli_summary.items():
        if k not in ("wall_seconds",):
            assert lab[k] == v, k
    assert lab["peak_stress_pa"] > 0  # tension positive
    h = r.lab_histories["tt2-S0"]
    csv = bondlab.read_csv(tmp_path / "cli" / "tt2-S0" / "history.csv", as_dict=True)
    for k in csv:
        a = np.asarray(h[k])
        if csv[k].dtype != object:
            assert np.array_equal(a.view(np.uint64), csv[k].view(np.uint64)), k
    assert len(r.history) > 0 and not r.stopped
    assert {"phase", "progress", "state", "lab"} <= set(events)


def test_scene_from_string_and_bad_input(tmp_path):
    with pytest.raises(ValueError, match="line 4"):
        bondlab.run('name = "x"\n[genesis]\nresolution = 4.0\nbogus = 1\n', out=tmp_path)
    with pytest.raises(ValueError, match="threads"):
        bondlab.run(SCENE, out=tmp_path, threads=0)


LONG = SCENE.split("[[steps]]\nkind = \"lab\"")[0] + "[[steps]]\nkind = \"cycle\"\ncycles = 100000000\n"


def test_stop_from_the_progress_callback_keeps_the_checkpoints(tmp_path):
    """An exception in the progress callback stops the run as Ctrl-C does."""

    class Stop(Exception):
        pass

    def cb(kind, data):
        if kind == "progress" and seen[0] == 2:  # inside the endless cycle step
            raise Stop()
        if kind == "state":
            seen[0] += 1

    seen = [0]
    with pytest.raises(Stop):
        bondlab.run(LONG, out=tmp_path, progress=cb)
    assert (tmp_path / "iso.ckpt").exists() and (tmp_path / "bonded-S0.ckpt").exists()


def test_ctrl_c_stops_cleanly(tmp_path):
    """A real SIGINT to a Python process running a scene: it stops within seconds, raises
    bondlab.Interrupted with the partial result, and the checkpoints stay."""
    script = textwrap.dedent(
        f"""
        import bondlab, signal, sys
        # Python's own Ctrl-C handler, even where the launcher left SIGINT ignored (as a
        # shell does for a command it puts in the background).
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            bondlab.run({LONG!r}, out={str(tmp_path)!r}, threads=1, progress=False)
        except bondlab.Interrupted as e:
            r = e.result
            print("STOPPED", r.stopped, ",".join(r.checkpoints), flush=True)
            sys.exit(3)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "bonded-S0.ckpt").exists():
        assert time.monotonic() < deadline and p.poll() is None, p.communicate()
        time.sleep(0.1)
    time.sleep(1.0)  # into the cycle step
    t = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert time.monotonic() - t < 10
    assert p.returncode == 3, (out, err)
    assert "STOPPED True iso,bonded-S0" in out
    assert (tmp_path / "history.csv").read_text().count("\n") > 1


# Two lab runs after the bonding, one at a time (jobs = 1): a stop can land inside the second
# (at half the strain rate, it takes about a second, 30,000 cycles).
TWO_LAB = SCENE.replace('name = "py-small"\n', 'name = "py-two-lab"\njobs = 1\n') + textwrap.dedent(
    """
    [[steps]]
    kind = "lab"
    test = "ucs2"
    from = "bonded-S0"
    rate = 0.5
    """
)
TWO_LAB_FILES = ["history.csv", "tt2-S0/history.csv", "tt2-S0/summary.json", "ucs2-S0-r0.5/history.csv"]


@pytest.fixture(scope="module")
def two_lab_cli(cli, tmp_path_factory):
    """The uninterrupted run of TWO_LAB by the command line."""
    d = tmp_path_factory.mktemp("two-lab")
    (d / "scene.toml").write_text(TWO_LAB)
    cli("run", d / "scene.toml", "--out", d / "cli", "--threads", "1")
    return d / "cli"


def stripped_summary(path):
    s = json.loads(path.read_text())
    s.pop("wall_seconds")
    return s


def assert_same_as_uninterrupted(out, ref):
    for f in TWO_LAB_FILES:
        if f.endswith(".json"):
            assert stripped_summary(out / f) == stripped_summary(ref / f), f
        else:
            assert (out / f).read_bytes() == (ref / f).read_bytes(), f
    assert stripped_summary(out / "ucs2-S0-r0.5/summary.json") == stripped_summary(ref / "ucs2-S0-r0.5/summary.json")


def test_a_stop_inside_the_genesis_ends_it_there_and_resume_gives_the_uninterrupted_run(tmp_path, two_lab_cli):
    """Stop after the third progress report of the genesis (progress every 10 cycles): the
    genesis ends there, before its end (no `iso.ckpt`: before the stop reached inside it, a
    genesis always ran to its end and saved), and a resumed run makes it again."""
    seen = []

    def cb(kind, data):
        if kind == "progress":
            seen.append(data[0])
            if len(seen) == 3:
                raise KeyboardInterrupt  # what Ctrl-C raises in the calling thread

    path = tmp_path / "scene.toml"
    path.write_text(TWO_LAB)
    with pytest.raises(bondlab.Interrupted) as e:
        bondlab.run(path, out=tmp_path / "out", threads=1, progress=cb, progress_every=10)
    r = e.value.result
    assert r.stopped and r.states == [] and r.lab == []
    assert seen == [10, 20, 30]  # no callback after the one that raised
    assert not (tmp_path / "out" / "iso.ckpt").exists()
    done = bondlab.run(path, out=tmp_path / "out", threads=1, resume=True, progress=False)
    assert not done.stopped and [s["name"] for s in done.states] == ["iso", "bonded-S0"]
    assert_same_as_uninterrupted(tmp_path / "out", two_lab_cli)


def test_a_stop_inside_a_lab_batch_keeps_the_finished_runs_and_resume_completes_it(tmp_path, two_lab_cli):
    """Ctrl-C as the first lab run finishes: the second, just started, stops at its next
    history sample and writes no summary; the checkpoints stay; resume runs only the second."""
    t_stop = []

    def cb(kind, data):
        if kind == "lab":
            t_stop.append(time.monotonic())
            raise KeyboardInterrupt

    path = tmp_path / "scene.toml"
    path.write_text(TWO_LAB)
    out = tmp_path / "out"
    with pytest.raises(bondlab.Interrupted) as e:
        bondlab.run(path, out=out, threads=1, progress=cb)
    waited = time.monotonic() - t_stop[0]
    r = e.value.result
    assert r.stopped and [s["name"] for s in r.lab] == ["tt2-S0"]
    assert set(r.checkpoints) == {"iso", "bonded-S0"} and all(os.path.exists(p) for p in r.checkpoints.values())
    # The second run had started (its folder exists) and was cut short (no summary), well
    # before it would have ended (the whole run takes seconds; the stop lands in 0.1 s polls).
    assert (out / "ucs2-S0-r0.5").is_dir() and not (out / "ucs2-S0-r0.5" / "summary.json").exists()
    ucs2_wall = json.loads((two_lab_cli / "ucs2-S0-r0.5" / "summary.json").read_text())["wall_seconds"]
    assert waited < max(1.0, 0.5 * ucs2_wall), (waited, ucs2_wall)
    done = bondlab.run(path, out=out, threads=1, resume=True, progress=False)
    assert [s["name"] for s in done.lab] == ["tt2-S0", "ucs2-S0-r0.5"] and not done.stopped
    assert_same_as_uninterrupted(out, two_lab_cli)
