"""Beauty mode on held-out SCUT faces: predicted rating gain and how far the shapes move.

The kernel beautifier and a ridge-regression rating predictor (on standardized distance
vectors) are both fitted on SCUT's training split only; the edit is applied to the test
split's faces. Displacement is the mean point motion in interocular units (1 = the distance
between the eye centres).
"""

from __future__ import annotations

import numpy as np


def add_arguments(parser) -> None:
    parser.add_argument("--quick", action="store_true", help="60 test faces per sex")
    parser.add_argument("--faces", type=int, default=400, help="test faces per sex (400)")


def run(args) -> dict:
    from tssw.modes import beauty_set
    from tssw.modes.beauty import BeautyModel

    n = 60 if args.quick else args.faces
    ts = beauty_set.load()
    out = {}
    for sex in ("F", "M"):
        s = ts.for_sex(sex)
        tr, te = s.subset(s.train), s.subset(~s.train)
        model = BeautyModel(tr)
        mu, sd = model.V.mean(0), model.V.std(0)
        X = (model.V - mu) / sd
        w = np.linalg.solve(X.T @ X + 10 * np.eye(X.shape[1]), X.T @ (tr.scores - tr.scores.mean()))

        base = float(tr.scores.mean())

        def predict(V, mu=mu, sd=sd, w=w, base=base):
            return ((V - mu) / sd) @ w + base

        faces = te.shapes[:n]
        V0 = beauty_set.distance_vectors(te.shapes, model.edges)
        edited = np.array([model.beautify(f) for f in faces])
        gain = predict(beauty_set.distance_vectors(edited, model.edges)) - predict(V0[:n])
        moved = np.linalg.norm(edited - faces, axis=2).mean(axis=1)
        out[sex] = {
            "train_faces": len(tr.scores), "test_faces": int(n),
            "predictor_r_test": float(np.corrcoef(predict(V0), te.scores)[0, 1]),
            "gain_mean": float(gain.mean()), "gain_median": float(np.median(gain)),
            "gain_positive": float((gain > 0).mean()), "score_sd": float(te.scores.std()),
            "moved_mean": float(moved.mean()), "moved_max": float(moved.max()),
        }  # fmt: skip
    print("Beauty on held-out SCUT-FBP5500 faces (k=5, sigma=0.3 interocular units)")
    print(f"{'sex':4s}{'r(pred)':>9s}{'gain':>8s}{'median':>8s}{'>0':>6s}{'sd':>6s}"
          f"{'moved':>8s}{'max':>7s}")  # fmt: skip
    for sex, r in out.items():
        print(f"{sex:4s}{r['predictor_r_test']:9.2f}{r['gain_mean']:8.3f}{r['gain_median']:8.3f}"
              f"{r['gain_positive']:6.0%}{r['score_sd']:6.2f}{r['moved_mean']:8.3f}"
              f"{r['moved_max']:7.3f}")  # fmt: skip
    print("gain: predicted rating (1-5 scale) after minus before; moved: interocular units")
    return out
