#!/usr/bin/python3
"""Plots for AWARE-RT flights (Debian's python3-matplotlib and python3-numpy).

  aware_plots.py flight DIR [DIR ...]   per flight: trajectory (est vs gt: top, side, altitude), per-frame APE,
                                        yaw rate and lambda_obs over time, and the observability landscape
                                        (J_obs over world heading and time, the yaw on top) -> DIR/*.png
  aware_plots.py accuracy DIR           over an `aware bench accuracy` output: APE box plots per method
                                        (log scale), per scene with the seeds and the mean's interval,
                                        and the CDF of per-frame error -> DIR/*.png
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


def side_axis(g):
    """The horizontal direction the flight spreads along most (principal axis of x, y)."""
    xy = g[:, :2] - g[:, :2].mean(0)
    if len(xy) < 2 or not np.any(xy):
        return np.array([1.0, 0.0])
    _, _, vt = np.linalg.svd(xy, full_matrices=False)
    return vt[0]


def plot_flight(d):
    m = json.load(open(os.path.join(d, "metrics.json")))
    t, g, e, err = flight_errors(d)
    title = "%s, %s, seed %d: APE rmse %.3f m" % (m["scene"], m["method"], m["seed"], m["ape_rmse_m"] or float("nan"))
    # Views by extent: the top view, a side view along the main horizontal direction (so a vertical
    # flight is not a scribble), and altitude over time.
    extent = g.max(0) - g.min(0)
    horizontal = max(extent[0], extent[1], 1e-3)
    vertical_flight = extent[2] > 0.5 * horizontal
    fig = plt.figure(figsize=(12, 8))
    top = fig.add_subplot(2, 2, 1)
    side = fig.add_subplot(2, 2, 2)
    alt = fig.add_subplot(2, 1, 2)
    top.plot(g[:, 0], g[:, 1], "b-", label="ground truth")
    top.plot(e[:, 0], e[:, 1], "r--", label="estimate (aligned)")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view")
    top.legend(fontsize=8)
    if vertical_flight:  # a shaft: the vertical plane it spreads in, true to scale
        a = side_axis(g)
        o = g[:, :2].mean(0)
        side.plot((g[:, :2] - o) @ a, g[:, 2], "b-")
        side.plot((e[:, :2] - o) @ a, e[:, 2], "r--")
        side.set_aspect("equal", adjustable="datalim")
        side.set_xlabel("horizontal, along (%.2f, %.2f) (m)" % (a[0], a[1]))
        side.set_title("side view (vertical flight, to scale)")
    else:  # mostly level: the height profile over the distance flown, height exaggerated
        s_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(g[:, :2], axis=0), axis=1))])
        side.plot(s_m, g[:, 2], "b-")
        side.plot(s_m, e[:, 2], "r--")
        side.set_xlabel("horizontal distance flown (m)")
        side.set_title("height profile (z exaggerated)")
    side.set_ylabel("z (m)")
    alt.plot(t, g[:, 2], "b-", label="ground truth")
    alt.plot(t, e[:, 2], "r--", label="estimate (aligned)")
    alt.set_xlabel("time (s)")
    alt.set_ylabel("altitude z (m)")
    fig.suptitle(title)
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
    out = [os.path.join(d, "trajectory.png"), os.path.join(d, "traces.png")]
    if os.path.exists(os.path.join(d, "landscape.csv")):
        out.append(plot_landscape(d, title))
    return out


def plot_landscape(d, title):
    """J_obs over world heading (vertical) and time, relative to the frame's best heading, with the
    vehicle's yaw and the best heading on top: where the predictor wants to look and where it looks."""
    ls = np.genfromtxt(os.path.join(d, "landscape.csv"), delimiter=",", names=True)
    if ls.size == 0 or ls.ndim == 0:
        raise ValueError("%s/landscape.csv has no frames" % d)
    cols = [n for n in ls.dtype.names if n.startswith("j_body_deg_")]
    body_deg = np.array([float(n[len("j_body_deg_"):].replace("m", "-")) for n in cols])
    j = np.column_stack([ls[n] for n in cols])
    t, yaw_deg = ls["t_s"], np.degrees(ls["yaw_rad"])
    step = 1.0 if len(body_deg) < 2 else float(np.median(np.diff(np.sort(body_deg))))
    world = np.arange(-180.0, 180.0, step)
    img = np.full((len(world), len(t)), np.nan)
    for i in range(len(t)):  # body-frame candidates turned by the frame's yaw onto the world grid
        w = (body_deg + yaw_deg[i] + 180.0) % 360.0 - 180.0
        idx = np.clip(np.round((w + 180.0) / step).astype(int), 0, len(world) - 1)
        row = j[i]
        ok = np.isfinite(row) & (row > 0)
        if ok.any():
            img[idx[ok], i] = np.log10(row[ok] / row[ok].min())
    fig, ax = plt.subplots(figsize=(12, 5))
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.1
    im = ax.imshow(img, origin="lower", aspect="auto", cmap="viridis_r", vmin=0.0, vmax=1.0,
                   extent=[t[0] - dt / 2, t[-1] + dt / 2, -180.0 - step / 2, 180.0 - step / 2], interpolation="nearest")
    wrap = lambda a: (a + 180.0) % 360.0 - 180.0  # noqa: E731
    ax.plot(t, wrap(yaw_deg), "r.", ms=2, label="vehicle yaw")
    ax.plot(t, wrap(np.degrees(ls["best_heading_rad"])), "w.", ms=1.5, label="best heading")
    ax.set_ylim(-180, 180)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("world heading (deg)")
    ax.set_title(title + "\nJ_obs relative to the best heading (log10; dark: best)")
    fig.colorbar(im, ax=ax, label="log10 J_obs / J_obs(best)")
    ax.legend(loc="upper right", fontsize=8, markerscale=4)
    path = os.path.join(d, "landscape.png")
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_by_scene(root):
    """Per scene: a box per method over its seeds, the seeds as points (x: under 0.8 of the plan),
    the mean with its 95 % bootstrap interval."""
    table = json.load(open(os.path.join(root, "ape_table.json")))
    cells = table.get("cells", {})
    if not cells:
        return []
    progress = {}
    fl = os.path.join(root, "flights.csv")
    if os.path.exists(fl):
        for r in read_rows(fl):
            try:
                progress[(r["scene"], r["method"], int(r["seed"]))] = float(r["path_progress"])
            except ValueError:
                pass
    scenes = list(cells)
    cols = 4
    rows = (len(scenes) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    for k, scene in enumerate(scenes):
        ax = axes[k // cols][k % cols]
        methods = list(cells[scene])
        data = [[v for v in cells[scene][mth]["ape_by_seed"] if v is not None] for mth in methods]
        pos = np.arange(1, len(methods) + 1)
        ax.boxplot([d if d else [np.nan] for d in data], positions=pos, widths=0.6, showfliers=False)
        for i, mth in enumerate(methods):
            for seed, v in enumerate(cells[scene][mth]["ape_by_seed"], start=1):
                if v is None:
                    continue
                short = progress.get((scene, mth, seed), 1.0) < 0.8
                ax.plot(pos[i] + 0.12 * (seed - 3) / 2, v, "kx" if short else "k.", ms=5 if short else 4)
            c = cells[scene][mth]
            if c["mean"] is not None and c["ci95"][0] is not None:
                ax.errorbar(pos[i] + 0.3, c["mean"], yerr=[[c["mean"] - c["ci95"][0]], [c["ci95"][1] - c["mean"]]],
                            fmt="o", color="tab:red", ms=3, capsize=2)
        ax.set_yscale("log")
        ax.set_xticks(pos)
        ax.set_xticklabels(methods, rotation=60, fontsize=7)
        ax.set_title(scene, fontsize=9)
        if k % cols == 0:
            ax.set_ylabel("APE rmse (m)")
    for k in range(len(scenes), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle("APE per scene over %s seeds: box, seeds (x: under 0.8 of the plan), mean and 95 %% interval (red)"
                 % table.get("seeds", "?"))
    fig.tight_layout()
    out = os.path.join(root, "ape_by_scene.png")
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return [out]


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
    out = [os.path.join(root, "ape_boxplot.png"), os.path.join(root, "ape_cdf.png")]
    if os.path.exists(os.path.join(root, "ape_table.json")):
        out += plot_by_scene(root)
    return out


def read_rows(path):
    with open(path) as f:
        head = f.readline().strip().split(",")
        return [dict(zip(head, line.strip().split(","))) for line in f if line.strip()]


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
    fig, axes = plt.subplots(3, 2, figsize=(12, 12))
    # The warm start (behaviour cloning) shaded in every panel over steps.
    clone_end = None
    if "clone" in col and (col["clone"] > 0).any():
        clone_end = steps[col["clone"] > 0].max()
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
    # Held-out evaluation (eval_log.csv, eval_episodes.csv): the deterministic policy on unseen seeds.
    vh, vr = read_csv(os.path.join(root, "eval_log.csv")) if os.path.exists(os.path.join(root, "eval_log.csv")) else ([], [])
    ax_r, ax_a = axes[2][0], axes[2][1]
    if vr:
        v = {h: np.array([float(r[i]) for r in vr]) for i, h in enumerate(vh)}
        ax_r.plot(v["steps"], v["reward_per_frame_mean"], "o-", label="reward per frame (mean over scenes)")
        ax_a.plot(v["steps"], v["ape_rmse_mean_m"], "o-", label="mean")
        ax_a.plot(v["steps"], v["ape_rmse_median_m"], "s-", label="median")
        ph, pr = read_csv(os.path.join(root, "eval_episodes.csv"))
        if pr:
            pi = {h: i for i, h in enumerate(ph)}
            for scene in sorted(set(r[pi["scene"]] for r in pr)):
                sel = [r for r in pr if r[pi["scene"]] == scene]
                ax_a.plot([float(r[pi["steps"]]) for r in sel], [float(r[pi["ape_rmse_m"]]) for r in sel], ".", ms=4,
                          alpha=0.6, label=scene)
        ax_a.set_yscale("log")
        ax_r.legend(fontsize=8)
        ax_a.legend(fontsize=7)
    else:
        for ax in (ax_r, ax_a):
            ax.text(0.5, 0.5, "no held-out evaluation yet", ha="center", va="center", transform=ax.transAxes)
    ax_r.set_title("held-out evaluation: reward per frame")
    ax_a.set_title("held-out evaluation: APE rmse (m)")
    for ax in (ax_r, ax_a):
        ax.set_xlabel("steps (frames)")
    if clone_end is not None:
        for row in axes:
            for ax in row:
                if ax is not axes[0][1]:
                    ax.axvspan(0, clone_end, color="0.9", zorder=0)
        axes[0][0].text(0.01, 0.97, "warm start (cloning)", transform=axes[0][0].transAxes, va="top", fontsize=8)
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
