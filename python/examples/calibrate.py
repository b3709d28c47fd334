"""Calibration sketch: how the compressive-to-tensile strength ratio C/T of a bonded brick
moves with the bonds' tensile strength.

One scene: a quick brick (resolution 5) is made once, bonded three times with soft-bond
tensile strengths sb_ten = 10, 20 and 40 MPa (everything else the S0 variant), and each
bonded brick goes through the direct tension test tt2 and the unconfined compression test
ucs2 at a strain rate of 1/s. C/T is |peak stress of ucs2| / peak stress of tt2. Writes
``calibrate.png`` (and the scene's files) into the output folder.

Run:  python python/examples/calibrate.py [--out DIR] [--threads N]
"""

import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402

import bondlab  # noqa: E402

STRENGTHS = [10e6, 20e6, 40e6]  # Pa, the bonds' tensile strength sb_ten


def scene_text(strengths):
    variants = ",\n".join(
        f'  {{ tag = "T{s / 1e6:g}", soft = 0.0, cut = 1.0, ten = {s!r} }}' for s in strengths
    )
    labs = "\n".join(
        f'[[steps]]\nkind = "lab"\ntest = "{test}"\nfrom = "bonded-T{s / 1e6:g}"\n'
        for s in strengths
        for test in ("tt2", "ucs2")
    )
    return f"""name = "calibrate"

[genesis]
resolution = 5.0

[output]
vtk = false

[[steps]]
kind = "genesis"
state = "iso"

[[steps]]
kind = "bond"
from = "iso"
variants = [
{variants},
]

{labs}"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("out", "calibrate"))
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()

    t0 = time.monotonic()
    result = bondlab.run(scene_text(STRENGTHS), out=args.out, threads=args.threads)
    peaks = {(s["variant"], s["test"]): s["peak_stress_pa"] for s in result.lab}
    xs, ratios = [], []
    print(f"{'sb_ten (MPa)':>12} {'T (MPa)':>10} {'C (MPa)':>10} {'C/T':>8}")
    for s in STRENGTHS:
        tag = f"T{s / 1e6:g}"
        tension = peaks[(tag, "tt2")]  # Pa, > 0 (tension positive)
        compression = -peaks[(tag, "ucs2")]  # Pa, the ucs2 peak is negative
        xs.append(s / 1e6)
        ratios.append(compression / tension)
        print(f"{s / 1e6:12g} {tension / 1e6:10.3f} {compression / 1e6:10.3f} {ratios[-1]:8.3f}")

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(xs, ratios, "o-")
    ax.set_xlabel("bond tensile strength sb_ten (MPa)")
    ax.set_ylabel("C/T = |peak ucs2| / peak tt2 (-)")
    ax.set_title("quick brick (resolution 5), S0 bonds, strain rate 1/s")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    png = os.path.join(args.out, "calibrate.png")
    fig.savefig(png, dpi=120)
    print(f"wrote {png} ({time.monotonic() - t0:.1f} s, {result.threads} thread(s))")


if __name__ == "__main__":
    main()
