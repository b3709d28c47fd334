"""What `progress=True` shows, through the real event path (a scene run in Rust calling
back into Python), with stand-ins for tqdm and for a notebook's display."""

import sys
import textwrap
import types

import pytest

import bondlab

# A genesis alone (resolution 4): relax (a known cycle count), relax-solve and servo.
GENESIS = textwrap.dedent(
    """\
    name = "py-progress"
    [genesis]
    resolution = 4.0
    [output]
    history_every = 100
    vtk = false
    [[steps]]
    kind = "genesis"
    state = "iso"
    """
)


class FakeBar:
    made = []

    def __init__(self, total=None, desc="", unit="", leave=True):
        self.total, self.desc, self.n, self.postfix, self.closed = total, desc, 0, "", False
        FakeBar.made.append(self)

    def update(self, k):
        assert k >= 0
        self.n += k

    def set_postfix_str(self, s, refresh=True):
        self.postfix = s

    def close(self):
        self.closed = True

    written = []

    @classmethod
    def write(cls, line):
        cls.written.append(line)


def notebook(monkeypatch):
    """A Jupyter kernel as bondlab sees one: IPython.get_ipython() is a ZMQInteractiveShell,
    and IPython.display.display(..., display_id=True) returns a handle to update."""
    shown = []

    class ZMQInteractiveShell:
        pass

    class Handle:
        def __init__(self, text):
            shown.append([text])

        def update(self, obj, raw=False):
            shown[-1].append(obj["text/plain"])

    ip = types.ModuleType("IPython")
    ip.get_ipython = lambda: ZMQInteractiveShell()
    disp = types.ModuleType("IPython.display")
    disp.display = lambda obj, raw=False, display_id=False: Handle(obj["text/plain"])
    ip.display = disp
    monkeypatch.setitem(sys.modules, "IPython", ip)
    monkeypatch.setitem(sys.modules, "IPython.display", disp)
    return shown


def test_notebook_with_tqdm_gets_a_bar_per_phase(monkeypatch, tmp_path):
    notebook(monkeypatch)
    auto = types.ModuleType("tqdm.auto")
    auto.tqdm = FakeBar
    monkeypatch.setitem(sys.modules, "tqdm", types.ModuleType("tqdm"))
    monkeypatch.setitem(sys.modules, "tqdm.auto", auto)
    FakeBar.made.clear()
    FakeBar.written.clear()
    r = bondlab.run(GENESIS, out=tmp_path, threads=1, progress_every=20)
    bars = {b.desc: b for b in FakeBar.made}
    assert list(bars) == ["relax", "relax-solve", "servo"]
    relax = bars["relax"]
    # The relax phase has a cycle count: the bar knows it and gets within one progress
    # interval of it.
    assert relax.total and 0 <= relax.total - relax.n < 20
    assert bars["servo"].total is None and bars["servo"].n > 0
    assert "ratio" in relax.postfix and "Pa" in relax.postfix
    assert all(b.closed for b in FakeBar.made)
    assert len(FakeBar.written) == 1 and FakeBar.written[0].startswith("iso: ")
    assert r.checkpoints["iso"] in FakeBar.written[0]


def test_notebook_without_tqdm_updates_one_line_in_place(monkeypatch, tmp_path):
    shown = notebook(monkeypatch)
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # import fails: not installed
    bondlab.run(GENESIS, out=tmp_path, threads=1, progress_every=20)
    # One display per phase, updated in place, then one for the saved state.
    heads = [lines[0] for lines in shown]
    assert heads[:3] == ["relax: starting", "relax-solve: starting", "servo: starting"]
    assert heads[3].startswith("iso: ") and len(shown) == 4
    updates = shown[0][1:]
    assert updates and all(u.startswith("relax: ") and "cycles/s" in u for u in updates)


def test_a_log_gets_plain_lines(capsys, tmp_path):
    bondlab.run(GENESIS, out=tmp_path, threads=1, progress_every=20)
    out = capsys.readouterr().out.splitlines()
    assert out[:3] == ["relax ...", "relax-solve ...", "servo ..."]
    assert out[3].startswith("iso: ") and len(out) == 4
