"""The quick start of the README from Python: design, verify, simulate the robot of the
paper's section 5, and plot states, inputs and the path with matplotlib.

    pip install maturin matplotlib && pip install ./crates/netmpc-py
    python examples/python/robot.py            # writes out/python-robot/*.png

The design takes 10-15 s (the GIL is released while it runs; stages are printed).
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import netmpc  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "out" / "python-robot"


def progress(event):
    if event["kind"] == "stage":
        print(f"== {event['name']}", file=sys.stderr)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    model = netmpc.load_model(ROOT / "examples" / "robot" / "robot.toml")
    print(model)
    design = netmpc.design(model, progress=progress)
    report = design.verify()
    print(f"verify: {'VERIFIED' if report['verified'] else 'FAILED'} "
          f"({report['certified']} certified, {report['empirical']} empirical, "
          f"{report['violated']} violated)")
    design.save(OUT / "design.json")

    run = netmpc.simulate(design, ROOT / "examples" / "robot" / "paper.toml")
    s = run.summary
    print(f"{s['steps']} steps: IAE {s['iae']:.4f}, input violations {s['input_violations']}, "
          f"escapes {s['escapes']}, uncertified steps {s['uncertified_steps']}")
    tr, units = run.trace, run.trace.attrs["units"]

    fig, axes = plt.subplots(len(design.state_names), 1, sharex=True, figsize=(8, 9))
    for ax, name in zip(axes, design.state_names):
        ax.plot(tr["t"], tr[name])
        ax.set_ylabel(f"{name} [{units[name]}]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Robot tracking error (netmpc.simulate)")
    fig.savefig(OUT / "states.png", dpi=120)

    fig, ax = plt.subplots(figsize=(8, 4))
    for name in design.input_names:
        ax.step(tr["t"], tr[name], where="post", label=f"{name} [{units[name]}]")
    for b in model.input_set.get("u_max", []):
        ax.axhline(b, color="k", lw=0.8, ls="--")
        ax.axhline(-b, color="k", lw=0.8, ls="--")
    ax.set_xlabel("t [s]")
    ax.legend()
    ax.grid(True, alpha=0.3)
    ax.set_title("Torque deviations and the input bounds")
    fig.savefig(OUT / "inputs.png", dpi=120)

    if run.path is not None:
        fig, ax = plt.subplots(figsize=(6, 6))
        ax.plot(run.path["x_ref"], run.path["y_ref"], "k--", label="reference")
        ax.plot(run.path["x"], run.path["y"], label="robot")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend()
        ax.set_title("Path")
        fig.savefig(OUT / "path.png", dpi=120)
    print(f"figures in {OUT}")


if __name__ == "__main__":
    main()
