#!/usr/bin/python3
"""Plots for AWARE-RT flights (Debian's python3-matplotlib and python3-numpy).

  aware_plots.py flight DIR [DIR ...]   per flight: trajectory (est vs gt, top view), per-frame APE,
                                        yaw rate and lambda_obs over time -> DIR/*.png
  aware_plots.py accuracy DIR           over an `aware bench accuracy` output: APE box plots per method
                                        (log scale) and the CDF of per-frame error -> DIR/*.png
  aware_plots.py training DIR           over an `aware train` output: reward terms, episode APE, KL,
                                        explained variance and the policy's spread per update -> DIR/training.png
"""
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_tum(path):
    d = np.loadtxt(path, ndmin=2)
    return d[:, 0], d[:, 1:4]


def umeyama(x, y):
    """R, t minimising |R x + t - y|^2 (no scale), as evo aligns."""
    mx, my = x.mean(0), y.mean(0)
    c = (y - my).T @ (x - mx) / len(x)
    u, _, vt = np.linalg.svd(c)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    return r, my - r @ mx


def flight_errors(d):
    tg, g = read_tum(os.path.join(d, "gt.tum"))
    te, e = read_tum(os.path.join(d, "est.tum"))
    n = min(len(g), len(e))
    g, e, t = g[:n], e[:n], tg[:n]
    r, tr = umeyama(e, g)
    ea = e @ r.T + tr
    return t, g, ea, np.linalg.norm(ea - g, axis=1)


def plot_flight(d):
    m = json.load(open(os.path.join(d, "metrics.json")))
    t, g, e, err = flight_errors(d)
    title = "%s, %s, seed %d: APE rmse %.3f m" % (m["scene"], m["method"], m["seed"], m["ape_rmse_m"] or float("nan"))
    fig, ax = plt.subplots(figsize=(8, 6))
    ax.plot(g[:, 0], g[:, 1], "b-", label="ground truth")
    ax.plot(e[:, 0], e[:, 1], "r--", label="estimate (aligned)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend()
    ax.set_title(title)
    fig.savefig(os.path.join(d, "trajectory.png"), dpi=100, bbox_inches="tight")
    plt.close(fig)
    tr = np.genfromtxt(os.path.join(d, "trace.csv"), delimiter=",", names=True)
    fig, axs = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    axs[0].plot(t, err)
    axs[0].set_ylabel("APE (m)")
    axs[0].set_title(title)
    axs[1].plot(tr["t_s"], tr["yaw_rate_rad_s"])
    axs[1].set_ylabel("yaw rate (rad/s)")
    axs[2].plot(tr["t_s"], tr["lambda_obs"])
    axs[2].set_ylabel("lambda_obs")
    axs[2].set_xlabel("time (s)")
    fig.savefig(os.path.join(d, "traces.png"), dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [os.path.join(d, "trajectory.png"), os.path.join(d, "traces.png")]


def plot_accuracy(root):
    per_method = {}
    frames = {}
    for mf in sorted(glob.glob(os.path.join(root, "runs", "*", "*", "seed*", "metrics.json"))):
        d = os.path.dirname(mf)
        m = json.load(open(mf))
        if m.get("ape_rmse_m") is None:
            continue
        per_method.setdefault(m["method"], []).append(m["ape_rmse_m"])
        try:
            frames.setdefault(m["method"], []).extend(flight_errors(d)[3].tolist())
        except (OSError, ValueError):
            pass
    if not per_method:
        print("no flights with results under %s/runs" % root, file=sys.stderr)
        return []
    names = sorted(per_method)
    fig, ax = plt.subplots(figsize=(10, 5))
    ax.boxplot([per_method[n] for n in names], labels=names)
    ax.set_yscale("log")
    ax.set_ylabel("APE rmse per flight (m)")
    ax.set_title("APE by method over scenes and seeds")
    fig.savefig(os.path.join(root, "ape_boxplot.png"), dpi=100, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 5))
    for n in names:
        v = np.sort(np.array(frames.get(n, [])))
        if len(v):
            ax.plot(v, np.arange(1, len(v) + 1) / len(v), label=n)
    ax.set_xscale("log")
    ax.set_xlabel("per-frame APE (m)")
    ax.set_ylabel("fraction of frames")
    ax.legend()
    fig.savefig(os.path.join(root, "ape_cdf.png"), dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [os.path.join(root, "ape_boxplot.png"), os.path.join(root, "ape_cdf.png")]


def read_csv(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
        rows = [line.strip().split(",") for line in f if line.strip()]
    return head, rows


def plot_training(root):
    head, rows = read_csv(os.path.join(root, "train_log.csv"))
    if not rows:
        raise ValueError("%s/train_log.csv has no updates yet" % root)
    col = {h: np.array([float(r[i]) for r in rows]) for i, h in enumerate(head)}
    steps = col["steps"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    ax = axes[0][0]
    for k in ("r_acc_mean", "r_exp_mean", "r_smooth_mean"):
        ax.plot(steps, col[k], label=k.replace("_mean", ""))
    ax.set_title("reward terms per frame (rollout mean)")
    ax.legend()
    ax = axes[0][1]
    eh, er = read_csv(os.path.join(root, "episodes.csv"))
    if er:
        ei = {h: i for i, h in enumerate(eh)}
        upd = np.array([float(r[ei["update"]]) for r in er])
        step_of = dict(zip(col["update"], steps))
        x = np.array([step_of.get(u, np.nan) for u in upd])
        for scene in sorted(set(r[ei["scene"]] for r in er)):
            sel = [i for i, r in enumerate(er) if r[ei["scene"]] == scene]
            ape = np.array([float(er[i][ei["ape_rmse_m"]]) for i in sel])
            ax.plot(x[sel], ape, "o", ms=3, label=scene)
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    ax.set_title("episode APE rmse (m) by scene")
    ax = axes[1][0]
    ax.plot(steps, col["approx_kl"], label="approx KL")
    ax.plot(steps, col["clip_frac"], label="clip fraction")
    ax.plot(steps, col["std_mean"], label="policy std")
    ax.legend()
    ax.set_xlabel("steps")
    ax = axes[1][1]
    ax.plot(steps, col["explained_var"], label="explained variance")
    ax.plot(steps, col["ep_return_mean"], label="reward per step (last 20 episodes)")
    ax.set_ylim(-1.5, 1.5)
    ax.legend()
    ax.set_xlabel("steps")
    out = os.path.join(root, "training.png")
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [out]


def main(argv):
    if len(argv) < 3 or argv[1] not in ("flight", "accuracy", "training"):
        print(__doc__, file=sys.stderr)
        return 2
    out = []
    try:
        if argv[1] == "flight":
            for d in argv[2:]:
                out += plot_flight(d)
        elif argv[1] == "training":
            out += plot_training(argv[2])
        else:
            out += plot_accuracy(argv[2])
    except (OSError, ValueError, KeyError) as e:
        print("aware plot: %s" % e, file=sys.stderr)
        return 2
    for p in out:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
