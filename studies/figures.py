"""The figures of the studies (not of a run): the detection limit of the counting bed and the
chapter-7 reproduction's figures. Built from swarmmap.viz's axes helpers."""
from __future__ import annotations

import numpy as np



def detection_figure(rows: list[dict]):
    """The detection limit: the share of runs that count one obstacle against its thickness in final
    localization sigmas, one line per localization model and robots-duration budget, for the grid
    filtration (left) and the point-cloud barcode of ``--method rips`` (right)
    (``studies/counting.py --detection``)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    keys = sorted({(r["model"], r["robots"], r["duration_s"]) for r in rows})
    for ax, key, title in ((axes[0], "counted", "grid filtration (chapter 5)"),
                           (axes[1], "cloud_counted", "point cloud (--method rips)")):
        for model, robots, duration in keys:
            sub = sorted((r for r in rows if (r["model"], r["robots"], r["duration_s"]) == (model, robots, duration)),
                         key=lambda r: r["thickness_m"])
            ax.plot([r["thickness_m"] / r["sigma_m"] for r in sub], [r[key] / r["runs"] for r in sub],
                    marker="o", ms=3,
                    color=f"C{sorted({m for m, _, _ in keys}).index(model)}",
                    ls=("-", "--", ":")[sorted({(n, d) for _, n, d in keys}).index((robots, duration)) % 3],
                    label=f"{model}, {robots} robots, {duration:g} s")
        ax.set_xscale("log")
        ax.set_xlabel("obstacle thickness / final localization sigma")
        ax.set_title(f"detection limit (one central square): {title}", fontsize="small")
    axes[0].set_ylabel("share of runs counted right")
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].legend(fontsize="x-small")
    return fig


def entropy_coverage_figure(rows: list[dict], envs: list, strategies: list):
    """Figs. 7.8-7.9: entropy and coverage against time, one column per environment."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.0 * len(envs), 6.5), layout="constrained")
    axes = np.atleast_2d(fig.subplots(2, len(envs)))
    for j, env in enumerate(envs):
        for k, s in enumerate(strategies):
            sub = [r for r in rows if r["env"] == env and r["strategy"] == s and r["model"] == "thesis"]
            if not sub:
                continue
            t = sub[0]["t"]
            for i, key in enumerate(("entropy", "coverage")):
                q25, q50, q75 = np.quantile([r[key] for r in sub], [0.25, 0.5, 0.75], axis=0)
                axes[i, j].plot(t, q50, color=f"C{k}", label=s)
                axes[i, j].fill_between(t, q25, q75, color=f"C{k}", alpha=0.2, lw=0)
        axes[0, j].set_title(env)
        axes[0, j].set_ylabel("mean map entropy (bits)")
        axes[1, j].set_ylabel("swarm coverage")
        axes[1, j].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize="small")
    return fig


def exploration_study_figures(rows: list[dict], swarm_rows: list[dict], cave=None, *, coverage_at) -> dict:
    """The figures of ``studies/reproduce_ch7.py``: entropy and coverage against time per environment
    and strategy (median and 25-75 % band, Figs. 7.8-7.9), the consensus norms and coverage against
    swarm size on Freiburg at the fractions ``coverage_at`` of the run (Fig. 7.11), and the cave's
    final maps (Fig. 7.4)."""
    from matplotlib.figure import Figure

    out = {}
    envs = list(dict.fromkeys(r["env"] for r in rows))
    strategies = list(dict.fromkeys(r["strategy"] for r in rows))
    if envs:
        out["ch7_entropy_coverage.png"] = entropy_coverage_figure(rows, envs, strategies)
    fig = Figure(figsize=(10.0, 3.8), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    fifty = [r for r in swarm_rows if r["robots"] == max(x["robots"] for x in swarm_rows)][0]
    a1.plot(np.arange(len(fifty["norms"])), fifty["norms"], "o", ms=3)
    a1.set_ylim(0, 1.05)
    a1.set_xlabel("robot")
    a1.set_ylabel("normalised 2-norm of P")
    a1.set_title(f"Fig. 7.11a: {fifty['robots']} robots")
    sizes = sorted({r["robots"] for r in swarm_rows})
    t = fifty["t"]
    for at in sorted({min(int(np.searchsorted(t, f * t[-1])), len(t) - 1) for f in coverage_at}):
        q = np.array([np.quantile([r["coverage"][at] for r in swarm_rows if r["robots"] == n], [0.25, 0.5, 0.75])
                      for n in sizes])
        a2.errorbar(sizes, q[:, 1], yerr=[q[:, 1] - q[:, 0], q[:, 2] - q[:, 1]], marker="o", capsize=3,
                    label=f"{t[at]:g} s")
    a2.legend(fontsize="small")
    a2.set_xlabel("robots")
    a2.set_ylabel("swarm coverage")
    a2.set_title("Fig. 7.11b")
    out["ch7_freiburg.png"] = fig
    maps = [r for r in rows if r.get("map") is not None and r["model"] == "thesis"]
    if maps:
        fig = Figure(figsize=(3.4 * len(maps), 3.6), layout="constrained")
        for ax, r in zip(np.atleast_1d(fig.subplots(1, len(maps))), maps):
            p, obs = r["map"]
            extent = cave.bounds_m if cave is not None else None
            ax.imshow(np.where(obs, 1 - p, np.nan), origin="lower", cmap="gray", vmin=0, vmax=1, extent=extent,
                      interpolation="nearest")
            ax.set_title(f"{r['env']}, {r['strategy']}: robot 0")
        out["ch7_maps.png"] = fig
    return out
