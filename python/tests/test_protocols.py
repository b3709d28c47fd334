"""Python results against the command line's on the same inputs, bit for bit."""

import math
import threading

import numpy as np
import pytest

import bondlab
from conftest import REPO

# Every protocol on every model it has closed-form checks for (bondlab verify's plan).
PLAN = [
    ("pull", "linear"),
    ("shear", "linear"),
    ("pull", "softbond"),
    ("pull-unload", "softbond"),
    ("shear-bond", "softbond"),
    ("bend", "softbond"),
    ("twist", "softbond"),
    ("sn-tension", "springnetwork"),
    ("sn-shear", "springnetwork"),
]


def same(a, b):
    """Equal bit for bit, NaN in the same places (an empty CSV cell)."""
    a = np.asarray(a)
    b = np.asarray(b)
    assert a.shape == b.shape
    if a.dtype == object or b.dtype == object:
        return list(a) == list(b)
    return np.array_equal(a.view(np.uint64), b.astype(np.float64).view(np.uint64))


def assert_same_table(py, csv):
    assert list(py.keys()) == list(csv.keys())
    for k in py.keys():
        assert same(np.asarray(py[k], dtype=object if k in ("contact", "bond_status", "events") else np.float64), csv[k]), k


def test_catalogue_matches_the_cli(cli):
    text = cli("models").stdout
    cat = bondlab.models()
    assert [m["name"] for m in cat] == ["linear", "softbond", "springnetwork"]
    # The CLI prints each model's name on a line of its own, then its indented table.
    sections, current = {}, None
    for line in text.splitlines():
        if line and not line.startswith(" "):
            current = sections.setdefault(line.strip(), [])
        elif current is not None:
            current.append(line)
    assert list(sections) == [m["name"] for m in cat]
    for m in cat:
        for p in m["properties"]:
            assert p["unit"] and p["range"] and p["access"] in ("rw", "ro")
            line = next(l for l in sections[m["name"]] if l.split()[:1] == [p["name"]])
            want = f"  {p['name']:<14} {p['unit']:<8} {p['default']:<10} {p['access']:<4} {p['range']:<28} {p['description']}"
            assert line == want


@pytest.mark.parametrize("name,model", PLAN)
def test_named_protocol_matches_cli_bit_for_bit(cli, tmp_path, name, model):
    cli("protocol", name, "--model", model, "--out", tmp_path / "cli")
    r = bondlab.protocol(name, model=model, out=tmp_path / "py", as_dict=True)
    assert r.passed and r.checks, r.text
    # The files written are the same bytes.
    for f in (tmp_path / "cli").iterdir():
        assert (tmp_path / "py" / f.name).read_bytes() == f.read_bytes(), f.name
    # The arrays in memory are the CSV's numbers exactly.
    csv = bondlab.read_csv(tmp_path / "cli" / f"{name}.csv", as_dict=True)
    if "step" in csv and set(csv) == set(r.history):
        assert_same_table(r.history, csv)
    else:  # a protocol whose one CSV is the wide table
        assert (tmp_path / "cli" / f"{name}.csv").exists()


def test_history_columns_units_and_summary():
    r = bondlab.protocol("pull", model=bondlab.Model("softbond", sb_ten=10e6))
    units = bondlab.columns()
    assert list(r.history.columns) == list(units)
    assert r.history.attrs["units"] == units
    assert units["normal_stress"] == "Pa" and units["normal_force"] == "N"
    s = r.summary[0]
    # The peak is taken every step, so it is at least every recorded stress; tension positive.
    assert s["peak_tension"]["stress"] >= r.history["normal_stress"].max() > 0
    assert math.isclose(s["peak_tension"]["stress"], 10e6, rel_tol=1e-9)
    assert s["failure_mode"] == "tension"
    # Energy balance of the last record: work = strain + dissipated, to the trapezoidal
    # rule's error over the breakage step (a few parts in 1e8 here).
    last = r.history.iloc[-1]
    assert math.isclose(last["work"], last["energy_strain"] + last["energy_dissipated"], rel_tol=1e-6)


def test_overrides_match_cli_set(cli, tmp_path):
    cli("protocol", "pull", "--model", "softbond", "--set", "sb_ten=7e6", "--set", "sb_coh=3e7", "--out", tmp_path / "cli")
    r = bondlab.protocol("pull", model=bondlab.Model("softbond", sb_ten=7e6, sb_coh=3e7), out=tmp_path / "py")
    assert (tmp_path / "py" / "pull.csv").read_bytes() == (tmp_path / "cli" / "pull.csv").read_bytes()
    assert math.isclose(r.summary[0]["peak_tension"]["stress"], 7e6, rel_tol=1e-9)


@pytest.mark.parametrize(
    "args,kwargs",
    [
        (["--model", "softbond", "--set", "sb_ten=-1"], dict(model="softbond", sb_ten=-1)),
        (["--model", "softbond", "--set", "nope=1"], dict(model="softbond", nope=1)),
        (["--model", "hertz"], dict(model="hertz")),
    ],
)
def test_bad_input_is_valueerror_with_the_cli_message(cli, tmp_path, args, kwargs):
    p = cli("protocol", "pull", *args, "--out", tmp_path, check=False)
    assert p.returncode == 2
    message = p.stderr.strip().removeprefix("error: ")
    name = kwargs.pop("model")
    with pytest.raises(ValueError) as e:
        bondlab.protocol("pull", model=bondlab.Model(name, **kwargs))
    assert str(e.value) == message


def test_unknown_protocol_is_valueerror(cli, tmp_path):
    p = cli("protocol", "nope", "--out", tmp_path, check=False)
    with pytest.raises(ValueError) as e:
        bondlab.protocol("nope")
    assert str(e.value) == p.stderr.strip().removeprefix("error: ")


TOML = REPO / "harness" / "protocols" / "linear-load-slide-unload.toml"


def test_toml_protocol_path_and_string_match_cli(cli, tmp_path):
    cli("protocol", "--file", TOML, "--out", tmp_path / "cli")
    by_path = bondlab.protocol(TOML, out=tmp_path / "py", as_dict=True)
    for f in (tmp_path / "cli").iterdir():
        assert (tmp_path / "py" / f.name).read_bytes() == f.read_bytes(), f.name
    csv = bondlab.read_csv(tmp_path / "cli" / f"{TOML.stem}.csv", as_dict=True)
    assert_same_table(by_path.history, csv)
    by_text = bondlab.protocol(TOML.read_text(), as_dict=True)
    assert_same_table(by_text.history, csv)
    assert [s["label"] for s in by_text.summary] == ["equal balls", "ball on wall"]


def test_toml_string_errors_name_line_and_key():
    with pytest.raises(ValueError, match="line 2, `dtt`: unknown field"):
        bondlab.protocol('model = "linear"\ndtt = 1e-6\n')


def test_contact_stepper_matches_the_harness_driver(cli, tmp_path):
    """The same motion as the TOML protocol's first contact, stepped from Python."""
    cli("protocol", "--file", TOML, "--out", tmp_path / "cli")
    csv = bondlab.read_csv(tmp_path / "cli" / f"{TOML.stem}.csv", as_dict=True)
    mask = csv["contact"] == "equal balls"
    ref = {k: v[mask] for k, v in csv.items()}

    c = bondlab.Contact(
        bondlab.Model("linear", fric=0.5),
        r1=1.25e-3,
        r2=1.25e-3,
        methods=[{"deformability": {"emod": 1e8, "kratio": 2.5}}],
        dt=1e-6,
        label="equal balls",
        as_dict=True,
    )
    parts = [c.record()]
    for steps, v in [(1000, (-0.01, 0, 0)), (2000, (0, 0.01, 0)), (500, (0, 0, 0)), (1500, (0.01, 0, 0))]:
        parts.append(c.move(steps, velocity=v, record_every=10))
    got = {k: np.concatenate([np.atleast_1d(np.asarray(p[k], dtype=object if k in ("contact", "bond_status", "events") else None)) for p in parts]) for k in ref}
    assert c.steps == 5000
    for k in ref:
        assert same(got[k].astype(object) if ref[k].dtype == object else got[k].astype(np.float64), ref[k]), k


def test_contact_rejects_bad_input():
    with pytest.raises(ValueError, match="dt"):
        bondlab.Contact("linear", dt=0.0)
    with pytest.raises(ValueError, match="geometry"):
        bondlab.Contact("linear", r1=-1.0)
    with pytest.raises(ValueError, match="methods"):
        bondlab.Contact("linear", methods=[{"melt": {}}])
    with pytest.raises(ValueError, match="sb_ten"):
        bondlab.Contact(bondlab.Model("softbond", sb_ten=-5))


def test_protocol_releases_the_gil():
    """Another Python thread keeps running while a protocol runs in Rust."""
    ticks = 0
    done = threading.Event()

    def work():
        for _ in range(2):
            bondlab.protocol("sn-shear")
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
    t.join()
    assert ticks > 1000
