"""Reconstruction accuracy: the paper's RMS table (its Sec. 5.6), literally and with noise.

Protocol (method.md item 1): M = N = 512; test functions g1..g5 on [0, 1]^2 (Nielson 1993);
point sets R100 (100 random), C160 (8 clusters of 20), F66 (a real face's 66 points scaled
into the frame); P0, P1, P2 are the positions in three consecutive frames (each frame moves
every point by N(0, 2 px)). MBA fits each frame alone; TSSW starts from MBA on P0 and steps
through P1, P2. RMS over the points of P1 and P2 and both surfaces (both hold g_r).

The "noisy localization" variant: the values are g at the *true* positions, but the solvers
only see the detected positions (true + N(0, sigma)); the RMS compares the fitted surface at
the true positions with g there.
"""

from __future__ import annotations

import numpy as np

from tssw.bench._scene import load_face
from tssw.lattice import LatticeGrid
from tssw.mba import mba
from tssw.solver import tssw_step

SIZE = 512
PAPER = {  # the paper's table: MBA R100, C160, F66 | TSSW R100, C160, F66
    "g1": (5.000, 2.467, 5.188, 4.959, 2.155, 4.666),
    "g2": (5.032, 2.466, 5.197, 4.978, 2.153, 4.659),
    "g3": (5.028, 2.451, 5.183, 4.968, 2.189, 4.644),
    "g4": (5.044, 2.469, 5.172, 4.991, 2.168, 4.703),
    "g5": (5.002, 2.458, 5.179, 4.979, 2.170, 4.743),
}


def test_functions():
    """The five functions of the paper on [0, 1]^2, each ``g(x, y)``."""
    return {
        "g1": lambda x, y: (
            0.75 * np.exp(-((9 * x + 1) ** 2) / 49 - (9 * y + 1) / 10)
            - 0.2 * np.exp(-((9 * x - 4) ** 2) - (9 * y - 7) ** 2)
        ),
        "g2": lambda x, y: (np.tanh(9 - 9 * x - 9 * y) + 1) / 9,
        "g3": lambda x, y: (1.25 + np.cos(5.4 * y)) / (6 + 6 * (3 * x - 1) ** 2),
        "g4": lambda x, y: np.exp(-20.25 * (x - 0.5) ** 2 - 20.25 * (y - 0.5) ** 2) / 3,
        "g5": lambda x, y: np.sqrt(np.maximum(64 / 81 - (x - 0.5) ** 2 - (y - 0.5) ** 2, 0)) - 0.5,
    }


def point_sets(rng):
    """R100, C160 and F66 positions P0 in the 512x512 frame, (K, 2) each."""
    r100 = rng.uniform(0, SIZE - 1, (100, 2))
    centres = rng.uniform(60, SIZE - 61, (8, 2))
    c160 = np.vstack([c + rng.normal(0, 15, (20, 2)) for c in centres])
    _, face = load_face()
    face = np.delete(face, [60, 64], axis=0)
    face = (face - face.mean(0)) / np.ptp(face, axis=0).max() * 0.6 * SIZE + SIZE / 2
    return {"R100": r100,
            "C160": np.clip(c160, 0, SIZE - 1), "F66": face}  # fmt: skip


def run_case(g, p0, rng, motion=2.0, noise=0.0, alpha=0.8, beta=1.0, level=6):
    """RMS of MBA and TSSW over frames 1 and 2 for one function and point set."""
    grid = LatticeGrid(SIZE, SIZE, level)
    true = [p0]
    for _ in range(2):
        true.append(np.clip(true[-1] + rng.normal(0, motion, p0.shape), 0, SIZE - 1))
    seen = [np.clip(t + rng.normal(0, noise, t.shape), 0, SIZE - 1) for t in true]
    values = [np.repeat(g(t[:, 0] / (SIZE - 1), t[:, 1] / (SIZE - 1))[:, None], 2, 1)
              for t in true]  # fmt: skip
    err_mba, err_tssw = [], []
    psi = mba(grid, seen[0], values[0])
    for t in (1, 2):
        psi_mba = mba(grid, seen[t], values[t])
        psi = tssw_step(grid, psi, seen[t], values[t], alpha, beta)
        err_mba.append(grid.evaluate(psi_mba, true[t]) - values[t])
        err_tssw.append(grid.evaluate(psi, true[t]) - values[t])
    k = len(p0)

    def rms(errs):
        return float(np.sqrt(sum(np.sum(e**2) for e in errs) / (k * 2)))

    return rms(err_mba), rms(err_tssw)


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="one seed, for tests")
    parser.add_argument("--seeds", type=int, default=10, help="random repetitions averaged")
    parser.add_argument("--noise", type=float, default=1.0, help="localization noise (px)")


def table(seeds, noise):
    out = {}
    for name, g in test_functions().items():
        row = np.zeros(6)
        for seed in range(seeds):
            rng = np.random.default_rng(seed)
            sets = point_sets(rng)
            for j, key in enumerate(("R100", "C160", "F66")):
                m, t = run_case(g, sets[key], rng, noise=noise)
                row[j] += m / seeds
                row[3 + j] += t / seeds
        out[name] = row.tolist()
    return out


def _print(title, rows, paper=True):
    print(f"\n{title}")
    print(f"{'':4}{'MBA R100':>11}{'C160':>9}{'F66':>9}{'TSSW R100':>11}{'C160':>9}{'F66':>9}"
          + ("   | paper: MBA R100/C160/F66, TSSW R100/C160/F66" if paper else ""))  # fmt: skip
    for name, row in rows.items():
        ours = "".join(f"{v:{11 if i in (0, 3) else 9}.2e}" for i, v in enumerate(row))
        ref = " ".join(f"{v:.3f}" for v in PAPER[name]) if paper else ""
        print(f"{name:4}{ours}   | {ref}")


def run(args) -> dict:
    seeds = 1 if args.quick else args.seeds
    literal = table(seeds, 0.0)
    noisy = table(seeds, args.noise)
    _print(f"literal protocol (values at the fitted points), mean of {seeds} seeds", literal)
    _print(f"noisy localization, sigma = {args.noise} px (values at the true points)", noisy,
           paper=False)  # fmt: skip
    wins = {k: [r[3 + j] < r[j] for j in range(3)] for k, r in literal.items()}
    nwins = {k: [r[3 + j] < r[j] for j in range(3)] for k, r in noisy.items()}
    print("\nTSSW lower than MBA (literal):", sum(map(sum, wins.values())), "of 15 cells;"
          " (noisy):", sum(map(sum, nwins.values())), "of 15 cells")  # fmt: skip
    return {"literal": literal, "noisy": noisy, "noise_px": args.noise, "seeds": seeds,
            "paper": PAPER, "columns": ["MBA R100", "MBA C160", "MBA F66",
                                        "TSSW R100", "TSSW C160", "TSSW F66"]}  # fmt: skip
