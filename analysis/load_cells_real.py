"""Issue 16: which error model explains the real IRMA4U load cells (FreeMotion02, Vicon)?

Diagnosis only (no estimator uses this): at the near-rest rows of the real free swing (Vicon
speed below 2 cm/s and 0.05 rad/s, acceleration below 0.1 m/s^2 and 0.5 rad/s^2, so the
inertial wrench is below ~0.3 N), the equilibrium residual ``W(zeta, tau) = w_g(zeta) -
Xi_l^T tau`` (:mod:`cdpr_pin.statics.wrench`) with the JSON mass properties and the measured
load cells should vanish. Linear least squares of the stacked residuals (moment rows divided
by 0.2 m) over candidate error models:

* ``offset``: ``tau = tau_true + b_i`` (4 per-cable offsets);
* ``scale``: ``tau = (1 + s_i) tau_true`` (4 per-cable scales);
* ``offset+scale`` (8); ``mass`` (a platform mass scale); ``mass+cog`` (mass scale and a COG
  offset, 4); ``offset+mass`` (5); ``force bias`` (a constant world force at the COG, 3).

Also the per-cable comparison of the measured tensions with the least-squares tensions of the
statics model at the Vicon pose (``tau_meas = a_i + b_i tau_pred``) and a check of the fit on
the other half of the rows (hold-out: first half vs second half in time).
Writes analysis/results/load_cells_real.{json,md}. Usage: ``python analysis/load_cells_real.py``.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np

import cdpr_pin
from cdpr_pin.resources import bologna_robot_json
from cdpr_pin.statics import wrench

DATA = Path(os.environ.get("CDPR_REAL_DATA", "/work/shared/data/irma4u_freemotion02"))
OUT = Path(__file__).resolve().parent / "results" / "load_cells_real"
ARM = 0.2  # [m] moment rows divided by this (a platform size)
V_MAX, W_MAX, A_MAX, ALPHA_MAX = 0.1, 0.5, 1.0, 5.0  # near-rest thresholds (SI)


def _smooth_derivative(t: np.ndarray, x: np.ndarray, width: int = 5) -> np.ndarray:
    """Central difference of a moving average (width rows) of x (N, k) over t."""
    kernel = np.ones(width) / width
    xs = np.column_stack([np.convolve(c, kernel, mode="same") for c in x.T])
    return np.gradient(xs, t, axis=0)


def motion(robot, t: np.ndarray, zeta: np.ndarray, R: np.ndarray) -> dict:
    """COG acceleration, angular velocity and acceleration (world) from the Vicon poses and
    the inertial wrench about P ``[m a_G; p'_G x m a_G + I_W alpha + w x I_W w]`` (N, 6)."""
    m, p_PG, I_G = robot.platform.mass, robot.platform.p_PG, robot.platform.I_G
    p_G = np.einsum("Nij,j->Ni", R, p_PG)
    a_G = _smooth_derivative(t, _smooth_derivative(t, zeta[:, :3] + p_G))
    dR = _smooth_derivative(t, R.reshape(-1, 9)).reshape(-1, 3, 3)
    W = dR @ np.swapaxes(R, 1, 2)
    w = 0.5 * np.stack(
        [W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]], 1
    )
    alpha = _smooth_derivative(t, w)
    I_W = R @ I_G @ np.swapaxes(R, 1, 2)
    Iw = np.einsum("Nij,Nj->Ni", I_W, w)
    moment = np.cross(p_G, m * a_G) + np.einsum("Nij,Nj->Ni", I_W, alpha) + np.cross(w, Iw)
    v = _smooth_derivative(t, zeta[:, :3])
    return {
        "v": v,
        "a": a_G,
        "w": w,
        "alpha": alpha,
        "inertial": np.concatenate([m * a_G, moment], axis=1),
    }


def near_rest(mo: dict) -> np.ndarray:
    """Rows near rest: small Vicon velocity and acceleration (edges of the log excluded)."""
    n = np.linalg.norm
    ok = (n(mo["v"], axis=1) < V_MAX) & (n(mo["w"], axis=1) < W_MAX)
    ok &= (n(mo["a"], axis=1) < A_MAX) & (n(mo["alpha"], axis=1) < ALPHA_MAX)
    ok[:10] = ok[-10:] = False
    return ok


def model_columns(robot, terms, tau: np.ndarray, model: str) -> tuple[np.ndarray, list[str]]:
    """d W / d(parameters) (N, 6, k) of an error model (module docstring) and the names."""
    xi = terms.xi  # (N, n, 6): W = w_g - sum_i tau_i xi_i
    n = tau.shape[1]
    cols, names = [], []
    parts = model.split("+")
    if "offset" in parts:  # tau_true = tau - b: W = w_g - Xi^T (tau - b)
        cols += [xi[:, i, :] for i in range(n)]
        names += [f"offset_{i + 1} [N]" for i in range(n)]
    if "scale" in parts:  # tau_true = tau (1 - s): dW/ds_i = tau_i xi_i
        cols += [tau[:, i, None] * xi[:, i, :] for i in range(n)]
        names += [f"scale_{i + 1} [-]" for i in range(n)]
    if "mass" in parts:  # (1 + dm) w_g
        cols.append(terms.weight_wrench)
        names.append("mass scale [-]")
    if "cog" in parts:  # p_G + R dG: moment (R dG) x m g
        weight = robot.platform.mass * robot.platform.gravity
        for k in range(3):
            arm = terms.R[:, :, k]
            cols.append(np.concatenate([np.zeros_like(arm), np.cross(arm, weight)], axis=1))
            names.append(f"cog_{'xyz'[k]} [m]")
    if "force" in parts:  # a constant world force f at the COG
        p_G = terms.R @ robot.platform.p_PG
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            cols.append(np.concatenate([np.tile(e, (len(p_G), 1)), np.cross(p_G, e)], axis=1))
            names.append(f"force_{'xyz'[k]} [N]")
    return np.stack(cols, axis=-1), names


def _scaled(W: np.ndarray) -> np.ndarray:
    out = np.array(W, dtype=float)
    out[:, 3:] /= ARM
    return out


def fit(
    robot,
    terms,
    tau: np.ndarray,
    inertial: np.ndarray,
    model: str,
    rows: np.ndarray,
    test: np.ndarray,
) -> dict:
    """Least squares of the residuals (inertial wrench removed) over the model on ``rows``;
    rms on ``test``."""
    r = _scaled(wrench.residual(terms, tau, -inertial))
    J = model_columns(robot, terms, tau, model)[0] if model != "none" else np.zeros((len(r), 6, 0))
    names = model_columns(robot, terms, tau, model)[1] if model != "none" else []
    Js = np.array(J)
    Js[:, 3:, :] /= ARM
    A, y = Js[rows].reshape(6 * int(rows.sum()), Js.shape[-1]), -r[rows].reshape(-1)
    p = np.linalg.lstsq(A, y, rcond=None)[0] if A.shape[1] else np.zeros(0)
    after = r + np.einsum("Nik,k->Ni", Js, p)
    sv = np.linalg.svd(A / np.maximum(np.linalg.norm(A, axis=0), 1e-30), compute_uv=False)

    def rms(W: np.ndarray, sel: np.ndarray) -> list[float]:
        return [
            float(np.sqrt(np.mean(W[sel, :3] ** 2))),
            float(ARM * np.sqrt(np.mean(W[sel, 3:] ** 2))),
        ]

    return {
        "model": model,
        "parameters": dict(zip(names, p.tolist())),
        "rms_force_moment_fit": rms(after, rows),
        "rms_force_moment_test": rms(after, test),
        "mean_force_after": after[rows, :3].mean(axis=0).tolist(),
        "condition": float(sv[0] / sv[-1]) if len(sv) else 1.0,
    }


def per_cable(terms, tau: np.ndarray, inertial: np.ndarray, rows: np.ndarray) -> list[dict]:
    """tau_meas = a + b tau_pred per cable (tau_pred: least-squares tensions at the pose)."""
    pred, _ = wrench.least_squares_tensions(terms, -inertial)
    out = []
    for i in range(tau.shape[1]):
        A = np.column_stack([np.ones(rows.sum()), pred[rows, i]])
        (a, b), *_ = np.linalg.lstsq(A, tau[rows, i], rcond=None)
        d = tau[rows, i] - pred[rows, i]
        out.append(
            {
                "cable": i + 1,
                "mean_pred": float(pred[rows, i].mean()),
                "mean_meas": float(tau[rows, i].mean()),
                "mean_diff": float(d.mean()),
                "sd_diff": float(d.std()),
                "offset_a": float(a),
                "slope_b": float(b),
                "pred_range": [float(pred[rows, i].min()), float(pred[rows, i].max())],
            }
        )
    return out


MODELS = ("none", "offset", "scale", "offset+scale", "mass", "mass+cog", "offset+mass", "force")


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = cdpr_pin.load_grab_json(bologna_robot_json("irma4u"))
    d = np.load(DATA / "freemotion02_vicon.npz")
    t, zeta, tau = d["t"], d["zeta"], d["tau"]
    terms = wrench.pose_terms(robot, zeta)
    mo = motion(robot, t, zeta, terms.R)
    rest = near_rest(mo) & np.all(tau > 5.0, axis=1)
    half = t < np.median(t[rest])
    first, second = rest & half, rest & ~half
    inertial = mo["inertial"]
    results = {
        "rows_at_rest": int(rest.sum()),
        "rows": len(t),
        "mass": robot.platform.mass,
        "p_PG": robot.platform.p_PG.tolist(),
        "models": [],
        "holdout": [],
        "inertial_rms_force_moment": [
            float(np.sqrt(np.mean(inertial[rest, :3] ** 2))),
            float(np.sqrt(np.mean(inertial[rest, 3:] ** 2))),
        ],
        "per_cable": per_cable(terms, tau, inertial, rest),
        "net_force_at_rest": wrench.residual(terms, tau, -inertial)[rest, :3].mean(axis=0).tolist(),
        "net_force_at_rest_static": wrench.residual(terms, tau)[rest, :3].mean(axis=0).tolist(),
    }
    results["static_models"] = [fit(robot, terms, tau, 0 * inertial, m, rest, rest) for m in MODELS]
    for m in MODELS:
        results["models"].append(fit(robot, terms, tau, inertial, m, rest, rest))
        results["holdout"].append(fit(robot, terms, tau, inertial, m, first, second))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.with_suffix(".json").write_text(json.dumps(results, indent=1))
    OUT.with_suffix(".md").write_text(report(results))
    print(report(results))


def _round(x: list[float], k: int = 2) -> list[float]:
    return np.round(x, k).tolist()


def report(r: dict) -> str:
    lines = [
        f"FreeMotion02 near-rest rows: {r['rows_at_rest']} of {r['rows']}; JSON mass "
        f"{r['mass']:.3f} kg; inertial wrench rms {_round(r['inertial_rms_force_moment'], 3)}; "
        f"mean residual force {_round(r['net_force_at_rest'])} N (without the inertial "
        f"wrench {_round(r['net_force_at_rest_static'])} N)",
        "",
        "| model | rms force / moment [N, N m] | hold-out rms (fit 1st half, test 2nd) | "
        "condition | parameters (all rest rows) | parameters (1st half) |",
        "|---|---|---|---|---|---|",
    ]
    for m, h in zip(r["models"], r["holdout"]):
        par = ", ".join(f"{k} {v:.4g}" for k, v in m["parameters"].items())
        par1 = ", ".join(f"{v:.4g}" for v in h["parameters"].values())
        f, mo = m["rms_force_moment_fit"]
        hf, hm = h["rms_force_moment_test"]
        lines.append(
            f"| {m['model']} | {f:.2f} / {mo:.3f} | {hf:.2f} / {hm:.3f} | "
            f"{m['condition']:.3g} | {par} | {par1} |"
        )
    lines += ["", "Without the inertial wrench (static model only):", ""]
    for m in r["static_models"]:
        f, mo = m["rms_force_moment_fit"]
        lines.append(f"- {m['model']}: rms {f:.2f} N / {mo:.3f} N m")
    lines += [
        "",
        "| cable | mean predicted [N] | mean measured [N] | mean diff [N] | sd diff [N] | "
        "a [N] | b |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in r["per_cable"]:
        lines.append(
            f"| {c['cable']} | {c['mean_pred']:.1f} | {c['mean_meas']:.1f} | "
            f"{c['mean_diff']:.1f} | {c['sd_diff']:.1f} | {c['offset_a']:.1f} | "
            f"{c['slope_b']:.3f} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
