"""Block scenes (kind = "blocks") from Python against `bondlab run` on the same scene."""


import numpy as np
import pytest

import bondlab

CYLINDER = """\
kind = "blocks"
name = "py-cylinder"
[specimen]
geometry = "cylinder-tet"
size = "quick"
[[models]]
group = 0
kind = "springnetwork"
[[models]]
group = 1
kind = "softbond"
[test]
kind = "squeeze"
steps = 200
history_every = 20
"""

# The quick plate, two Poisson's ratios, solves cut short (the rows are compared, not judged).
HOLE = """\
kind = "blocks"
name = "py-hole"
[specimen]
geometry = "plate-hole"
size = "quick"
[[models]]
group = 0
kind = "springnetwork"
poisson = 0.25
[[models]]
group = 1
kind = "springnetwork"
poisson = 0.0
[test]
kind = "hole"
stress = [-10e6, -10e6, 10e6]
max_steps = 300
check_every = 100
ratio_limit = 1e-3
"""


def without_timings(table):
    """The rows table without its wall-time and rate columns, found by their headers."""
    lines = [line for line in table.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].split("|")]
    drop = {header.index("wall s"), header.index("contact-steps/s")}
    return [[c for k, c in enumerate(line.split("|")) if k not in drop] for line in lines]


@pytest.mark.parametrize("text,csvs", [(CYLINDER, ["squeeze-g0-springnetwork", "squeeze-g1-softbond"]), (HOLE, ["hole_profile"])])
def test_block_scene_matches_cli_bit_for_bit(cli, tmp_path, text, csvs):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    p = cli("run", path, "--out", tmp_path / "cli", check=False)
    assert p.returncode in (0, 1), p.stderr  # 1: a row failed its pass rule
    events = []
    r = bondlab.run(path, out=tmp_path / "py", threads=1, progress=lambda k, d: events.append(k))
    assert isinstance(r, bondlab.BlockSceneResult)
    assert sorted(r.histories) == csvs
    for stem in csvs:
        f = f"{stem}.csv"
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
        ref = bondlab.read_csv(tmp_path / "cli" / f, as_dict=True)
        for k, v in ref.items():
            got = np.asarray(r.histories[stem][k])
            if v.dtype != object:
                assert np.array_equal(got.view(np.uint64), v.view(np.uint64)), k
    # The rows: the command line's table, timings aside, and its numbers.
    assert without_timings(r.table) == without_timings((tmp_path / "cli" / "summary.md").read_text())
    assert without_timings(r.table) == without_timings(p.stdout)
    assert len(r.rows) == 2 and r.checkpoints == {} and not r.stopped
    for row in r.rows:
        if row["e"] is not None:
            assert row["e"]["input"] > 0 and row["e"]["bulk"] > 0  # Pa
        if row["hole"] is not None:
            assert row["hole"]["u_top"] > 0  # the crown opens
    assert events == ["phase", "phase_done"]
    assert r.passed == (p.returncode == 0)


def test_block_scene_errors_name_file_line_and_key(tmp_path):
    with pytest.raises(ValueError, match=r"line 2.*bogus|bogus.*line 2"):
        bondlab.run('kind = "blocks"\nbogus = 1\n', out=tmp_path)


def test_ctrl_c_stops_a_block_scene_inside_a_copy(tmp_path):
    """A real SIGINT while a long squeeze loads: the run stops within seconds (the flag is
    read every history interval), raises bondlab.Interrupted with the copies finished (none
    here: the only copy was cut short), and writes no summary or history for it."""
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    long = CYLINDER.replace("steps = 200", "steps = 2000000").replace(
        "[[models]]\ngroup = 1\nkind = \"softbond\"\n", ""
    )
    script = textwrap.dedent(
        f"""
        import bondlab, signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            bondlab.run({long!r}, out={str(tmp_path)!r}, threads=1, progress=False)
        except bondlab.Interrupted as e:
            r = e.result
            print("STOPPED", r.stopped, len(r.rows), flush=True)
            sys.exit(3)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "specimen.vtu").exists():
        assert time.monotonic() < deadline and p.poll() is None, p.communicate()
        time.sleep(0.1)
    time.sleep(1.0)  # into the loading (2,000,000 steps would take hours)
    t = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert time.monotonic() - t < 10
    assert p.returncode == 3, (out, err)
    assert "STOPPED True 0" in out
    assert not (tmp_path / "summary.md").exists()
    assert not list(tmp_path.glob("squeeze-*.csv"))
