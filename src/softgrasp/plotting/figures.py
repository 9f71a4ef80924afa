"""Figures from result tables (matplotlib only here; never re-runs a simulation).

Every function takes plain arrays or rows, draws one figure, and writes it as PNG and SVG
(each atomically: a kill never leaves a half-written figure under its final name).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from softgrasp._files import atomic_path
from softgrasp.errors import InvalidInputError

EXACT_RELATIVE_DIFFERENCE = 1e-12
"""Convergence errors at or below this are rounding (e.g. a Q_sec at its cap on both meshes): not
drawn, so that one 1e-16 point does not stretch a log axis over 14 decades."""

METRIC_LABELS = {"epsilon": "epsilon", "volume": "volume$^{1/6}$", "q_sec": "Q (ours, Q_sec)",
                 "q_dir": "Q_dir"}
METRIC_COLORS = {"epsilon": "tab:blue", "volume": "tab:orange", "q_sec": "tab:green",
                 "q_dir": "tab:olive"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # headless: figures are files
    matplotlib.rcParams["svg.hashsalt"] = "softgrasp"  # the same SVG ids on every run
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_stem: str | os.PathLike) -> list[Path]:
    stem = Path(out_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix in (".png", ".svg"):
        path = stem.with_suffix(suffix)
        with atomic_path(path) as temporary:  # the temporary keeps the suffix: same format
            fig.savefig(temporary, dpi=130, bbox_inches="tight", format=suffix[1:],
                        metadata={"Date": None} if suffix == ".svg" else None)  # no date:
            # regenerated files match
        paths.append(path)
    _pyplot().close(fig)
    return paths


def min_max(values: ArrayLike) -> np.ndarray:
    """Per-curve min-max normalisation (``docs/metrics.md#normalisation``); a constant curve maps
    to 0."""
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    if finite.size == 0 or finite.max() == finite.min():
        return np.where(np.isfinite(v), 0.0, np.nan)
    return (v - finite.min()) / (finite.max() - finite.min())


def plot_metric_vs_ground_truth(ground_truth: ArrayLike, metrics: Mapping[str, ArrayLike],
                                out_stem: str | os.PathLike, *, title: str = "",
                                monotonicity: Mapping[str, float] | None = None) -> list[Path]:
    """Normalised metrics against grasps sorted by the ground truth (the paper's Fig. 4).

    Args:
        ground_truth: Mean failure acceleration per grasp [m/s^2], shape (g,).
        metrics: Metric name -> value per grasp, shape (g,). ``volume`` is plotted as V^(1/6).
        out_stem: Output path without suffix.
        monotonicity: Optional metric name -> Mon_s, shown in the legend.
    """
    plt = _pyplot()
    gt = np.asarray(ground_truth, dtype=float)
    order = np.argsort(gt, kind="stable")
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(np.arange(len(gt)), min_max(gt[order]), "k-", lw=2, label="ground truth (shake)")
    for name, values in metrics.items():
        v = np.asarray(values, dtype=float)
        if name == "volume":
            v = np.cbrt(np.sqrt(np.maximum(v, 0.0)))
        label = METRIC_LABELS.get(name, name)
        if monotonicity and monotonicity.get(name) is not None:  # None: undefined (JSON)
            label += f" (mon {monotonicity[name]:.2f})"
        ax.plot(np.arange(len(gt)), min_max(v[order]), "o-", ms=3, lw=1,
                color=METRIC_COLORS.get(name), label=label)
    ax.set_xlabel("grasps, sorted by ground truth")
    ax.set_ylabel("normalised value")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, out_stem)


def plot_quality_vs_force(forces: ArrayLike, curves: Mapping[str, ArrayLike],
                          out_stem: str | os.PathLike, *, title: str = "",
                          ylabel: str = "normalised quality",
                          plateau_onsets: Mapping[str, float] | None = None,
                          normalise: bool = True,
                          xlabel: str = "grip force [N]") -> list[Path]:
    """Quality against grip force, one curve per label (the paper's Figs. 5 and 7).

    Args:
        forces: Grip force levels [N], shape (f,).
        curves: Label -> quality per force level, shape (f,).
        plateau_onsets: Label -> force [N] where the curve reaches its plateau (marked).
        normalise: Min-max normalise each curve.
        xlabel: Label of the force axis (e.g. the total squeeze force).
    """
    plt = _pyplot()
    f = np.asarray(forces, dtype=float)
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for i, (label, values) in enumerate(curves.items()):
        v = np.asarray(values, dtype=float)
        v = min_max(v) if normalise else v
        (line,) = ax.plot(f, v, "o-", ms=3, label=label, color=f"C{i}")
        onset_value = (plateau_onsets or {}).get(label)  # None: no plateau (strict JSON)
        if onset_value is not None and np.isfinite(onset_value):
            onset = float(onset_value)
            ax.axvline(onset, color=line.get_color(), ls=":", lw=1)
            ax.annotate(f"plateau {onset:.1f} N", (onset, np.nanmax(v)), fontsize=7,
                        color=line.get_color(), xytext=(3, -10 - 10 * i),
                        textcoords="offset points")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return _save(fig, out_stem)


def plot_timing(vertices: ArrayLike, series: Mapping[str, ArrayLike],
                out_stem: str | os.PathLike, *,
                reference: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                title: str = "") -> list[Path]:
    """Wall time per grasp against vertex count, with published reference numbers dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    for i, (label, seconds) in enumerate(series.items()):
        ax.plot(vertices, seconds, "o-", color=f"C{i}", label=label)
    for i, (label, (v, s)) in enumerate((reference or {}).items()):
        ax.plot(v, s, "s--", color=f"C{i}", alpha=0.6, label=label)
    ax.set_xlabel("object vertices")
    ax.set_ylabel("wall time per grasp [s]")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, out_stem)


def plot_success_rates(levels: Sequence[str], rates: Mapping[str, Sequence[float | None]],
                       out_stem: str | os.PathLike, *,
                       lows: Mapping[str, Sequence[float | None]] | None = None,
                       highs: Mapping[str, Sequence[float | None]] | None = None,
                       title: str = "") -> list[Path]:
    """Grouped bars: the success rate of each chooser (label) at each test level, with
    interval whiskers (the planning experiment).

    Args:
        levels: Test names along x (e.g. ``pickup``, ``shake 5 m/s^2``).
        rates: Chooser label -> success rate per level in [0, 1] (None: no grasps).
        lows, highs: Chooser label -> interval bounds per level (None: none).
    """
    plt = _pyplot()
    labels = list(rates)
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    width = 0.8 / max(1, len(labels))
    x = np.arange(len(levels))

    def numbers(values) -> np.ndarray:
        return np.array([np.nan if v is None else float(v) for v in values], dtype=float)

    for i, label in enumerate(labels):
        y = numbers(rates[label])
        offset = x - 0.4 + width * (i + 0.5)
        ax.bar(offset, np.nan_to_num(y), width, label=label, color=f"C{i}")
        if lows is not None and highs is not None:
            low, high = numbers(lows[label]), numbers(highs[label])
            keep = np.isfinite(low) & np.isfinite(high) & np.isfinite(y)
            ax.errorbar(offset[keep], y[keep], yerr=[y[keep] - low[keep], high[keep] - y[keep]],
                        fmt="none", ecolor="k", elinewidth=0.8, capsize=2)
    ax.set_xticks(x, levels)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, out_stem)


def plot_convergence(panels: Mapping[str, Mapping[str, Mapping[str, Sequence[float | None]]]],
                     out_stem: str | os.PathLike, *, mode: str = "value",
                     title: str = "") -> list[Path]:
    """A mesh-convergence study, one panel per quantity and one line per grasp.

    Args:
        panels: Quantity label -> {"sizes_mm": grasp -> mesh size h per resolution [mm],
            "values": grasp -> the quantity per resolution}, resolutions coarse to fine (None
            or NaN: missing).
        mode: ``"value"``: the quantity divided by its value on the finest mesh that has one,
            against h;
            ``"error"``: |q(h) - q(h_min)| / |q(h_min)| against h on log-log axes, with dashed
            slopes 1 and 2 through the median coarsest point.
    """
    if mode not in ("value", "error"):
        raise InvalidInputError(f"plot_convergence: mode must be 'value' or 'error', got "
                                f"{mode!r}")
    plt = _pyplot()
    from matplotlib.ticker import FuncFormatter

    # Plain millimetres: the meshes span less than a decade, where the default labels every
    # minor tick as "5x10^0" and they overlap.
    plain = FuncFormatter(lambda x, _: f"{x:g}")

    def numbers(values) -> np.ndarray:
        return np.array([np.nan if v is None else float(v) for v in values], dtype=float)

    count = max(1, len(panels))
    columns = min(4, count)
    rows = -(-count // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.0 * columns, 2.5 * rows), squeeze=False)
    grasps = sorted({g for panel in panels.values() for g in panel["values"]})
    colours = {g: f"C{i % 10}" for i, g in enumerate(grasps)}
    for ax, (label, panel) in zip(axes.flat, panels.items(), strict=False):
        starts = []
        for grasp, raw in panel["values"].items():
            h, v = numbers(panel["sizes_mm"][grasp]), numbers(raw)
            # The finest mesh with a value: the ground truth skips the finest meshes.
            last = np.flatnonzero(np.isfinite(v) & np.isfinite(h))
            if not last.size or v[last[-1]] == 0:
                continue
            h, v = h[:last[-1] + 1], v[:last[-1] + 1]
            finest = v[-1]
            if mode == "value":
                ax.plot(h, v / finest, "o-", ms=3, lw=1, color=colours[grasp], label=grasp)
            else:
                error = np.abs(v[:-1] - finest) / abs(finest)
                keep = np.isfinite(error) & (error > EXACT_RELATIVE_DIFFERENCE)
                ax.plot(h[:-1][keep], error[keep], "o-", ms=3, lw=1, color=colours[grasp],
                        label=grasp)
                if keep.size and keep[0]:
                    starts.append((h[0], error[0]))
        if mode == "error" and starts:
            h0, e0 = float(np.median([s[0] for s in starts])), float(np.median([s[1] for s in
                                                                                  starts]))
            hs = np.array([h0 / 2.5, h0])
            for slope, style in ((1, "--"), (2, ":")):
                ax.plot(hs, e0 * (hs / h0) ** slope, style, color="0.5", lw=1)
            ax.set_yscale("log")
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(plain)
        ax.xaxis.set_minor_formatter(plain)
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, which="both")
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("mesh size h [mm]", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("q / q(finest)" if mode == "value" else "|q - q(finest)| / |q(finest)|",
                      fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=min(6, len(labels)),
                   bbox_to_anchor=(0.5, -0.02 - 0.03 * ((len(labels) - 1) // 6)))
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out_stem)
