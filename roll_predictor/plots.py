"""Every figure of the package (matplotlib, Agg backend, no display needed).

Paper figures of Takano et al. (2003), reproduced on the linear 3-DOF model:

* Fig. 4: coupling terms ``a_beta_phi_dot``, ``a_beta_phi``, ``a_phi_beta``, ``a_phi_r`` against
  the roll moment arm ``h_s``, with ``K_phi`` and ``C_phi`` at nominal and +-20 %.
* Figs. 5-8: lane-change responses (steer, side slip, yaw rate, roll angle) for varied ``h_s``,
  ``K_phi``, front roll steer and rear roll steer, simulated with the exact ZOH discretisation.
  One sine steer, tuned on the given vehicle for a 3.6 m / 50 m lane change, drives every
  variant, so differences come from the vehicle alone.

Signals are plotted in degrees (and deg/s); signs as in :mod:`roll_predictor.model`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .model.manoeuvres import SineSteer, lane_change, sine_lane_change_steer  # noqa: E402
from .model.vehicle import GRAVITY, VehicleParams  # noqa: E402
from .model.yaw_roll import BETA, PHI, R, coupling_terms  # noqa: E402
from .prediction.warning import runs  # noqa: E402

#: Resolution of the written PNGs [dots per inch].
DPI = 100

#: (label, vehicle) pairs of one figure's variants.
Variants = Sequence[tuple[str, VehicleParams]]

_COUPLING_PANELS = (("a_beta_phi_dot", "a_beta_phi_dot [1/s]"), ("a_beta_phi", "a_beta_phi [1/s]"),
                    ("a_phi_beta", "a_phi_beta [1/s^2]"), ("a_phi_r", "a_phi_r [1/s]"))

_RESPONSE_PANELS = (("delta [deg]", None), ("beta [deg]", BETA), ("r [deg/s]", R),
                    ("phi [deg]", PHI))


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def valid_moment_arms(vehicle: VehicleParams, low: float = 0.2, high: float = 1.0,
                      n: int = 81, margin: float = 0.8, spare: float = 0.85) -> np.ndarray:
    """Roll moment arms [m] in ``[low, high]`` that stay valid for ``vehicle``.

    Valid even with ``K_phi`` cut to ``margin`` (``m_s g h_s < margin K_phi``), and at most
    ``spare`` times the ``h_s`` where the mass matrix turns singular (``m_s h_s = sqrt(m I_phi)``),
    where the coupling terms diverge and would flatten the rest of the plot.
    """
    ms = vehicle.sprung_mass
    limit = min(margin * vehicle.roll_stiffness / (ms * GRAVITY),
                spare * math.sqrt(vehicle.mass * vehicle.roll_inertia) / ms)
    return np.linspace(low, min(high, limit), n)


def coupling_variants(vehicle: VehicleParams) -> Variants:
    """Nominal vehicle and ``K_phi``, ``C_phi`` at +-20 % (the variants of Fig. 4)."""
    k, c = vehicle.roll_stiffness, vehicle.roll_damping
    return [("nominal", vehicle),
            ("K_phi +20 %", vehicle.with_values(roll_stiffness=1.2 * k)),
            ("K_phi -20 %", vehicle.with_values(roll_stiffness=0.8 * k)),
            ("C_phi +20 %", vehicle.with_values(roll_damping=1.2 * c)),
            ("C_phi -20 %", vehicle.with_values(roll_damping=0.8 * c))]


def fig4_coupling_terms(vehicle: VehicleParams, speed: float, path: Path) -> Path:
    """Fig. 4: coupling terms of A against ``h_s`` [m] at ``speed`` [m/s].

    Lines for ``K_phi`` and ``C_phi`` at nominal and +-20 %.
    """
    hs = valid_moment_arms(vehicle)
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    styles = ("k-", "r--", "r:", "b--", "b:")
    for (label, base), style in zip(coupling_variants(vehicle), styles):
        terms = [coupling_terms(base.with_values(roll_moment_arm=float(h)), speed) for h in hs]
        for ax, (key, ylabel) in zip(axes.flat, _COUPLING_PANELS):
            ax.plot(hs, [t[key] for t in terms], style, label=label)
            ax.set_ylabel(ylabel)
    for ax in axes.flat:
        ax.axvline(vehicle.roll_moment_arm, color="0.6", lw=0.8)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("roll moment arm h_s [m]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Fig. 4: coupling terms vs h_s at V = {speed * 3.6:.0f} km/h "
                 f"(roll steer f {vehicle.front_roll_steer:+.2f}, "
                 f"r {vehicle.rear_roll_steer:+.2f}; grey: nominal h_s)")
    fig.tight_layout()
    return _save(fig, path)


def lane_change_figure(variants: Variants, speed: float, steer: SineSteer, title: str,
                       path: Path, duration: float = 7.0) -> Path:
    """Four stacked panels (delta, beta, r, phi) of a lane change for each variant."""
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(variants)))
    for (label, vehicle), colour in zip(variants, colours):
        t, delta, x = lane_change(vehicle, speed, steer, duration)
        for ax, (_, index) in zip(axes, _RESPONSE_PANELS):
            signal = delta if index is None else x[:, index]
            ax.plot(t, np.degrees(signal), color=colour, label=label)
    for ax, (ylabel, _) in zip(axes, _RESPONSE_PANELS):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[-1].legend(fontsize=8, loc="upper right")
    fig.suptitle(f"{title}\nV = {speed * 3.6:.0f} km/h, sine steer "
                 f"{math.degrees(steer.amplitude):.2f} deg over {steer.duration:.2f} s")
    fig.tight_layout()
    return _save(fig, path)


def roll_moment_arm_variants(vehicle: VehicleParams, step: float = 0.3) -> Variants:
    """``h_s`` at nominal and +-``step`` [m] (Fig. 5), leaving out invalid values."""
    variants = []
    for h in (vehicle.roll_moment_arm - step, vehicle.roll_moment_arm, vehicle.roll_moment_arm
              + step):
        try:
            variants.append((f"h_s = {h:.3f} m", vehicle.with_values(roll_moment_arm=h)))
        except ValueError:  # outside the valid range for this vehicle: leave it out
            continue
    return variants


def roll_stiffness_variants(vehicle: VehicleParams, fraction: float = 0.1) -> Variants:
    """``K_phi`` at nominal and +-``fraction`` (Fig. 6)."""
    k = vehicle.roll_stiffness
    return [(f"K_phi = {f * k:.0f} N m/rad", vehicle.with_values(roll_stiffness=f * k))
            for f in (1.0 - fraction, 1.0, 1.0 + fraction)]


#: Roll-steer coefficients of Figs. 7-8 [rad/rad].
ROLL_STEER_VALUES = (-0.2, -0.1, 0.0, 0.1, 0.2)


def front_roll_steer_variants(vehicle: VehicleParams) -> Variants:
    """Front roll steer -0.2..0.2 with no rear roll steer (Fig. 7; < 0 is roll understeer)."""
    return [(f"eps_f = {e:+.1f}", vehicle.with_values(front_roll_steer=e, rear_roll_steer=0.0))
            for e in ROLL_STEER_VALUES]


def rear_roll_steer_variants(vehicle: VehicleParams) -> Variants:
    """Rear roll steer -0.2..0.2 with no front roll steer (Fig. 8; > 0 is roll understeer)."""
    return [(f"eps_r = {e:+.1f}", vehicle.with_values(rear_roll_steer=e, front_roll_steer=0.0))
            for e in ROLL_STEER_VALUES]


def fig5_roll_moment_arm(vehicle: VehicleParams, speed: float, steer: SineSteer,
                         path: Path) -> Path:
    """Fig. 5: lane change for ``h_s`` nominal and +-0.3 m."""
    return lane_change_figure(roll_moment_arm_variants(vehicle), speed, steer,
                              "Fig. 5: roll moment arm h_s +-0.3 m", path)


def fig6_roll_stiffness(vehicle: VehicleParams, speed: float, steer: SineSteer,
                        path: Path) -> Path:
    """Fig. 6: lane change for ``K_phi`` nominal and +-10 %."""
    return lane_change_figure(roll_stiffness_variants(vehicle), speed, steer,
                              "Fig. 6: roll stiffness K_phi +-10 %", path)


def fig7_front_roll_steer(vehicle: VehicleParams, speed: float, steer: SineSteer,
                          path: Path) -> Path:
    """Fig. 7: lane change for front roll steer -0.2..0.2 (rear 0)."""
    return lane_change_figure(front_roll_steer_variants(vehicle), speed, steer,
                              "Fig. 7: front roll steer (eps_f < 0: roll understeer), eps_r = 0",
                              path)


def fig8_rear_roll_steer(vehicle: VehicleParams, speed: float, steer: SineSteer,
                         path: Path) -> Path:
    """Fig. 8: lane change for rear roll steer -0.2..0.2 (front 0)."""
    return lane_change_figure(rear_roll_steer_variants(vehicle), speed, steer,
                              "Fig. 8: rear roll steer (eps_r > 0: roll understeer), eps_f = 0",
                              path)


#: File names written by :func:`write_paper_figures`.
PAPER_FIGURES = ("fig4_coupling_terms.png", "fig5_roll_moment_arm.png",
                 "fig6_roll_stiffness.png", "fig7_front_roll_steer.png",
                 "fig8_rear_roll_steer.png")


def write_paper_figures(vehicle: VehicleParams, speed: float, directory: str | Path
                        ) -> list[Path]:
    """Write Figs. 4-8 for ``vehicle`` at ``speed`` [m/s] into ``directory``; return the paths."""
    out = Path(directory)
    steer = sine_lane_change_steer(vehicle, speed)
    names = iter(PAPER_FIGURES)
    paths = [fig4_coupling_terms(vehicle, speed, out / next(names))]
    for figure in (fig5_roll_moment_arm, fig6_roll_stiffness, fig7_front_roll_steer,
                   fig8_rear_roll_steer):
        paths.append(figure(vehicle, speed, steer, out / next(names)))
    return paths


# --------------------------------------------------------------------------- replay evaluation
#: Panels of :func:`evaluation_figure`: (label, CSV column, truth field, scale to the unit).
EVALUATION_PANELS = (("steer delta [deg]", "steer", "steer", math.degrees(1.0)),
                     ("yaw rate r [deg/s]", "yaw_rate", "yaw_rate", math.degrees(1.0)),
                     ("roll phi [deg]", "roll", "roll", math.degrees(1.0)),
                     ("a_y [m/s^2]", "ay", "ay", 1.0),
                     ("LTR [-]", "ltr", "ltr", 1.0))

#: Shading of the warning levels (level, colour, label).
_WARNING_SHADES = ((1, "gold", "caution"), (2, "red", "critical"), (3, "grey", "unavailable"))


def _shade_warnings(axes: Sequence, t: np.ndarray, level: np.ndarray) -> None:
    """Shade the time spans at each level (caution yellow, critical red, unavailable grey)."""
    for value, colour, label in _WARNING_SHADES:
        for k, (i, j) in enumerate(runs(level == value)):
            for ax in axes:
                ax.axvspan(t[i], t[min(j + 1, t.size - 1)], color=colour, alpha=0.2, lw=0,
                           label=f"warning: {label}" if k == 0 and ax is axes[0] else None)


def evaluation_figure(rows: dict, truth: dict, path: Path, title: str = "",
                      ltr_limit: float = 0.9, t0: float | None = None) -> Path:
    """Estimate against truth over a replay, in the style of the paper's Figs. 10-11.

    Stacked panels: steer, yaw rate, roll, a_y and LTR (the predicted LTR peak dotted), the
    estimate solid and the truth dashed, warnings shaded; time [s] from ``t0`` (default: the
    first step). ``rows`` are the replay CSV columns (and ``steer`` [rad], the road-wheel
    angle the filter used, where known), ``truth`` the truth arrays (``t`` [s], SI, rad;
    ``{"t": []}`` for none).
    """
    t0 = rows["t"][0] if t0 is None else t0
    t, tt = rows["t"] - t0, np.asarray(truth["t"]) - t0
    keep = (tt >= t[0] - 0.5) & (tt <= t[-1] + 0.5)
    panels = [p for p in EVALUATION_PANELS if p[2] in truth or p[1] in rows]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.0 * len(panels) + 1), sharex=True)
    _shade_warnings(axes, t, rows["warning_level"].astype(int))
    for ax, (label, column, field, scale) in zip(axes, panels):
        if field in truth:
            ax.plot(tt[keep], scale * truth[field][keep], "k--", lw=1.2, label="truth")
        if column in rows:
            ax.plot(t, scale * rows[column], "b-", lw=1.2, label="estimate")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ltr_ax = axes[-1]
    ltr_ax.plot(t, rows["ltr_peak_predicted"], "m:", lw=1.0, label="predicted LTR peak")
    for sign in (1.0, -1.0):
        ltr_ax.axhline(sign * ltr_limit, color="r", lw=0.8, ls="-.",
                       label=f"|LTR| = {ltr_limit:g}" if sign > 0 else None)
    ltr_ax.set_ylim(-1.3, 1.3)
    handles, labels = [], []
    for ax in (axes[0], ltr_ax):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, fontsize=9, loc="upper center", ncol=len(labels),
               bbox_to_anchor=(0.5, 0.965), frameon=False)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title or "replay: estimate against truth")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    return _save(fig, Path(path))


def ltr_distribution_figure(peaks: Sequence[float], path: str | Path, ltr_limit: float = 0.9,
                            title: str = "") -> Path:
    """Histogram (log count) and exceedance curve of per-manoeuvre peak |LTR| over a fleet."""
    peaks = np.asarray(peaks, dtype=float)
    fig, (hist_ax, tail_ax) = plt.subplots(1, 2, figsize=(11, 4))
    edges = np.linspace(0.0, max(1.2, float(peaks.max()) if peaks.size else 1.2), 49)
    hist_ax.hist(peaks, bins=edges, color="C0", edgecolor="white", lw=0.3)
    hist_ax.set_yscale("log")
    hist_ax.set_xlabel("peak |LTR| of the manoeuvre [-]")
    hist_ax.set_ylabel("manoeuvres")
    ranked = np.sort(peaks)[::-1]
    tail_ax.step(ranked, np.arange(1, ranked.size + 1), where="post", color="C0")
    tail_ax.set_yscale("log")
    tail_ax.set_xlabel("peak |LTR| [-]")
    tail_ax.set_ylabel("manoeuvres with at least this peak")
    for ax in (hist_ax, tail_ax):
        ax.axvline(ltr_limit, color="r", lw=0.8, ls="-.", label=f"|LTR| = {ltr_limit:g}")
        ax.axvline(1.0, color="k", lw=0.8, ls=":", label="wheel lift")
        ax.grid(True, alpha=0.3)
    hist_ax.legend(fontsize=8)
    fig.suptitle(title or f"per-manoeuvre peak |LTR| ({peaks.size} manoeuvres)")
    fig.tight_layout()
    return _save(fig, Path(path))


#: Panels of the identification fit: (channel, label, scale to the plotted unit).
IDENTIFY_PANELS = (("yaw_rate", "yaw rate gyro_z [deg/s]", math.degrees(1.0)),
                   ("lateral_accel", "lateral specific force acc_y [m/s^2]", 1.0),
                   ("roll_rate", "roll rate gyro_x [deg/s]", math.degrees(1.0)))


def identification_figure(trace: Any, path: str | Path, title: str = "") -> Path:
    """Measured against fitted yaw rate, lateral specific force and roll rate of a fit.

    ``trace`` is a :class:`roll_predictor.identify.FitTrace` (segments joined by nan rows);
    the fitted signals include the estimated sensor offsets.
    """
    panels = [p for p in IDENTIFY_PANELS if p[0] in trace.channels]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(10, 2.6 * len(panels)),
                             squeeze=False)
    x = np.arange(len(trace.t))
    for ax, (channel, label, scale) in zip(axes[:, 0], panels):
        i = trace.channels.index(channel)
        ax.plot(x, scale * trace.measured[:, i], color="0.6", lw=0.8, label="measured")
        ax.plot(x, scale * trace.fitted[:, i], color="C0", lw=1.2, label="fitted model")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="upper right", ncol=2, fontsize="small")
    ticks = np.linspace(0, len(x) - 1, 7).astype(int)
    axes[-1, 0].set_xticks(ticks)
    axes[-1, 0].set_xticklabels([f"{trace.t[k]:.0f}" if np.isfinite(trace.t[k]) else ""
                                 for k in ticks])
    axes[-1, 0].set_xlabel("time in recording [s] (fitted segments joined)")
    fig.suptitle(title or "identification: measured against fitted")
    fig.tight_layout()
    return _save(fig, Path(path))
