"""Human labels, display units and glossary text of every result column, in one table.

Result columns keep their unit-suffixed machine names (``q_sec_n``, ``peak_von_mises_pa``) in
``results.csv``, ``analysis.json`` and ``ranking.json``; the report and the terminal show the
label and unit from :data:`COLUMNS` instead, and the report's glossary lists every column it
shows with its meaning. Adding a column is one line in :data:`COLUMNS`. A column without an
entry still works: its label is its name, its unit comes from the suffix (:data:`SUFFIX_UNITS`)
and the glossary says that it has no description yet.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Column:
    """How one result column is shown.

    Attributes:
        label: Short human label, without the unit ("gravity resistance Q_sec, B1").
        unit: Display unit ("N", "kPa", "mm"; "" for a pure number).
        meaning: One or two sentences for the glossary.
        scale: Display value = stored (SI) value * scale (1e3 for m -> mm).
        digits: Significant digits shown.
        short: Header in the terminal's fixed-width tables (default: the label).
    """

    label: str
    unit: str
    meaning: str
    scale: float = 1.0
    digits: int = 3
    short: str = ""

    @property
    def heading(self) -> str:
        """``label [unit]`` (or the label alone for a pure number)."""
        return f"{self.label} [{self.unit}]" if self.unit else self.label


_B1 = "budget B1, the paper's: each contact's cone scaled by its measured normal force, L1 union"
_B3 = "budget B3: every contact up to its measured normal force at once"
_DAMAGE = "at the target squeeze force (DefGraspSim's damage measures)"

COLUMNS: dict[str, Column] = {
    # identifiers and bookkeeping
    "rank": Column("rank", "", "Position in the ranking, 1 = best.", digits=0, short="rank"),
    "task_id": Column("grasp", "", "Task id: <object>-g<candidate index>.", short="grasp"),
    "status": Column("status", "", "ok, diverged (the solver found no equilibrium) or error.",
                     short="status"),
    "message": Column("why it failed", "", "The error that stopped the simulation of the grasp.",
                      short="why"),
    "object": Column("object", "", "Object name (built-in) or mesh file stem."),
    "grasp_index": Column("candidate", "", "Index of the grasp among the object's sampled "
                          "candidates.", digits=0),
    "vertex_count": Column("vertices", "", "Vertices of the tet mesh.", digits=0),
    "tet_count": Column("tets", "", "Tetrahedra of the tet mesh.", digits=0),
    "sampler_seed": Column("sampler seed", "", "Seed of the grasp sampler stream the candidate "
                           "came from (-1: read from a grasp file).", digits=0),
    "softgrasp_version": Column("softgrasp version", "", "Package version that computed the "
                                "row."),
    "git_revision": Column("git revision", "", "Source revision that computed the row (empty "
                           "outside a git checkout); a resumed run can mix revisions, listed "
                           "in environment.json's earlier_revisions."),
    "contact_count": Column("contacts", "", "Finger-object contact points at the target force.",
                            digits=0),
    "weight_n": Column("weight m g", "N", "Object weight."),
    "object_mass_kg": Column("mass", "g", "Object mass.", scale=1e3),
    "target_force_n": Column("target squeeze force", "N", "Total squeeze force of both fingers "
                             "the grasp is scored at (DefGraspSim's F* unless configured)."),
    "reached_force_n": Column("reached squeeze force", "N", "Total squeeze force at the frame "
                              "the metrics are read from."),
    "grip_force_n": Column("grip force per finger", "N", "Mean of the two fingers' normal "
                           "forces at the target frame."),
    # grasp quality metrics
    "q_sec_n": Column("gravity resistance Q_sec, B1", "N", "Largest gravity load the grasp "
                      f"resists in every direction, torque included ({_B1}); capped at "
                      "m g r_K.", short="Q_sec"),
    "q_dir_n": Column("gravity resistance Q_dir, B1", "N", "Q read along the 16 gravity "
                      f"directions: min_j min(s*(d_j), m g) ({_B1}).", short="Q_dir"),
    "q_sec_b3_n": Column("gravity resistance Q_sec, B3", "N", f"Q_sec with {_B3}; capped at "
                         "m g r_K.", short="Q_sec.B3"),
    "q_dir_b3_n": Column("gravity resistance Q_dir, B3", "N", f"Q_dir with {_B3}; capped at "
                         "m g."),
    "q_sec_uncapped_n": Column("Q_sec uncapped, B1", "N", "Q_sec without the m g r_K cap."),
    "q_dir_uncapped_n": Column("Q_dir uncapped, B1", "N", "min_j s*(d_j) without the m g cap."),
    "q_sec_b3_uncapped_n": Column("Q_sec uncapped, B3", "N", "Q_sec (B3) without the cap."),
    "q_dir_b3_uncapped_n": Column("Q_dir uncapped, B3", "N", "min_j s*(d_j) with B3, without "
                                  "the m g cap: the largest weight the grasp holds in all 16 "
                                  "directions."),
    "q_proj_n": Column("Q_proj, B1", "N", "Ablation: Q of the force-space projection (ignores "
                       "torque)."),
    "q_sec_over_weight": Column("Q_sec as a fraction of the weight, B1", "", "Q_sec / (m g).",
                                short="Q/mg"),
    "q_sec_b3_over_weight": Column("Q_sec as a fraction of the weight, B3", "",
                                   "Q_sec (B3) / (m g)."),
    "weight_margin": Column("weight margin", "x", "Q_dir (B3, uncapped) / (m g): how many "
                            "times its weight the grasp holds in its worst gravity direction; "
                            "at least 1 means it is predicted to hold."),
    "epsilon_n": Column("epsilon (Ferrari-Canny), B1", "N", "Radius of the largest ball "
                        f"around the origin inside the grasp wrench space ({_B1}); 0 without "
                        "force closure.", short="eps"),
    "volume_n6": Column("GWS volume, B1", "N^6", "6D volume of the grasp wrench space "
                        f"({_B1}).", digits=3, short="vol"),
    "force_closure": Column("force closure", "", "The wrench space contains the origin in its "
                            "interior."),
    "hull_status": Column("hull", "", "How the wrench-space hull came out (force_closure, "
                          "no_force_closure, degenerate)."),
    "finger_count": Column("fingers in contact", "", "Fingers touching the object.", digits=0),
    "plateau_onset_n": Column("plateau onset", "N", "Total squeeze force from which the ranking "
                              "metric stays within 5 % of its final value (for at least three "
                              "load steps); empty while the metric is still rising at the "
                              "target force.", short="plateau"),
    "min_squeeze_force_n": Column("squeeze force to reach the quality", "N", "Smallest total "
                                  "squeeze force at which the ranking metric reaches the asked "
                                  "quality (resolution: one load step); empty if never.",
                                  short="F(Q)"),
    "min_grip_force_n": Column("grip force per finger to reach the quality", "N", "The same, "
                               "as the mean finger force.", short="F(Q)/finger"),
    "excluded_by": Column("excluded by", "", "The limit (--max-stress, --max-deformation) a "
                          "grasp exceeds; it is not ranked.", short="limit"),
    # damage
    "peak_von_mises_pa": Column("peak stress (von Mises)", "kPa", "Largest element von Mises "
                                f"stress {_DAMAGE}.", scale=1e-3, short="stress"),
    "mean_von_mises_pa": Column("mean stress (von Mises)", "kPa", "Rest-volume-weighted mean "
                                f"element von Mises stress {_DAMAGE}.", scale=1e-3,
                                short="stress.mean"),
    "max_deformation_m": Column("max deformation", "mm", "Largest vertex displacement once the "
                                f"best-fit rigid motion is removed, {_DAMAGE}.", scale=1e3,
                                short="deform"),
    "mean_deformation_m": Column("mean deformation", "mm", "Volume-weighted mean of that "
                                 f"displacement, {_DAMAGE}.", scale=1e3, short="deform.mean"),
    "strain_energy_j": Column("strain energy", "mJ", f"Elastic strain energy {_DAMAGE}.",
                              scale=1e3, short="energy"),
    # ground truth
    "linear_instability_m_s2": Column("linear instability", "m/s^2", "Shake ground truth: mean "
                                      "over the 16 directions of the acceleration that shakes "
                                      "the object out (capped); higher is better."),
    "min_failure_accel_m_s2": Column("worst-direction failure acceleration", "m/s^2",
                                     "Smallest of the 16 failure accelerations."),
    "pickup_success": Column("pickup held", "", "The object stayed between the fingers when "
                             "the platform was removed under gravity.", short="lifted"),
    "pickup_reason": Column("pickup outcome", "", "ok (held where it was squeezed), settled "
                            "(held where it came to rest, e.g. after swinging down about the "
                            "fingers), diverged (no equilibrium) or lost_contact."),
    "shake_criterion": Column("shake criterion", "", "slip-onset (quasi-static onset of gross "
                              "slip) or contact-loss (DefGraspSim's dynamic rule)."),
    "shake_censored_count": Column("directions held at the cap", "", "Shake directions whose "
                                   "failure level is above the cap (censored).", digits=0),
    "ground_truth_censored": Column("ground truth censored", "", "Some direction held at the "
                                    "cap: the linear instability is a lower bound."),
    # the squeeze at the target frame (experiments.patch)
    "closing_displacement_m": Column("finger displacement", "mm", "Closing displacement of "
                                     "each finger at the target force, from first contact.",
                                     scale=1e3, short="disp"),
    "contact_area_m2": Column("contact area", "mm^2", "Sum of the lumped surface areas (a "
                              "third of each adjacent surface triangle, deformed) of the "
                              "vertices that carry finger force, both fingers; overestimates "
                              "the patch by about half a ring of elements.", scale=1e6,
                              short="area"),
    "contact_area_faces_m2": Column("contact area (full triangles)", "mm^2", "Area of the "
                                    "surface triangles whose three vertices are loaded by one "
                                    "finger; underestimates the patch by about half a ring.",
                                    scale=1e6, short="area.faces"),
    "mesh_size_m": Column("mesh size h", "mm", "Median rest length of the tet edges.",
                          scale=1e3, short="h"),
    # times
    "squeeze_wall_time_s": Column("squeeze time", "s", "Wall time of the squeeze."),
    "shake_wall_time_s": Column("pickup + shake time", "s", "Wall time of the ground truth."),
    "metrics_wall_time_s": Column("metrics time", "s", "Wall time of the metrics of every "
                                  "load step."),
    "wall_time_s": Column("task time", "s", "Wall time of the whole task."),
    # monotonicity tables
    "metric": Column("metric", "", "The quality metric (and its budget).", short="metric"),
    "objects": Column("objects", "", "Objects averaged over.", digits=0, short="objects"),
    "grasps": Column("grasps", "", "Grasps counted.", digits=0),
    "held": Column("grasps that held", "", "Grasps whose ground truth is above 0.", digits=0),
    "p1_mon_ch": Column("P1 monotonicity", "", "Protocol P1: Coble-Hines monotonicity of the "
                        "metric over each grasp's squeeze, averaged (1 = never decreases).",
                        short="P1.mon"),
    "p2_mon_signed": Column("P2 signed monotonicity", "", "Protocol P2: signed monotonicity of "
                            "the metric over grasps sorted by the ground truth (1: ranks like "
                            "the shake, -1: the reverse).", short="P2.mon_s"),
    "p2_mon_ch": Column("P2 monotonicity", "", "Protocol P2, unsigned Coble-Hines score.",
                        short="P2.mon"),
    "spearman": Column("Spearman rho", "", "Rank correlation of metric and ground truth.",
                       short="spearman"),
    "spearman_ci_low": Column("Spearman 95 % low", "", "Lower bootstrap bound."),
    "spearman_ci_high": Column("Spearman 95 % high", "", "Upper bootstrap bound."),
    "kendall": Column("Kendall tau_b", "", "Rank correlation of metric and ground truth.",
                      short="kendall"),
    "kendall_ci_low": Column("Kendall 95 % low", "", "Lower bootstrap bound."),
    "kendall_ci_high": Column("Kendall 95 % high", "", "Upper bootstrap bound."),
    "kendall_censored": Column("Kendall tau (censored)", "", "Kendall's tau with the ground "
                               "truth of a grasp held at the cap as a lower bound: a pair "
                               "whose order that hides counts as a tie.",
                               short="kendall.cens"),
    "kendall_censored_ci_low": Column("Kendall (censored) 95 % low", "",
                                      "Lower bootstrap bound."),
    "kendall_censored_ci_high": Column("Kendall (censored) 95 % high", "",
                                       "Upper bootstrap bound."),
    "censored": Column("censored grasps", "", "Grasps whose shake held at the cap in some "
                       "direction (their ground truth is a lower bound).", digits=0),
    "comparison": Column("comparison", "", "Metric a - metric b: the difference of their mean "
                         "Spearman rho over objects."),
    "spearman_difference": Column("rho difference", "", "Mean Spearman rho of a minus that of "
                                  "b, over the objects where each is defined."),
    "spearman_difference_ci_low": Column("rho difference 95 % low", "", "Lower bound of a "
                                         "paired bootstrap (grasps resampled within objects, "
                                         "the same resample for both metrics)."),
    "spearman_difference_ci_high": Column("rho difference 95 % high", "", "Upper bound of "
                                          "the paired bootstrap."),
    "objects_supported": Column("supported objects", "", "Objects with at least 5 grasps that "
                                "held.", digits=0),
    "spearman_difference_supported": Column("rho difference, supported", "", "The difference "
                                            "over the supported objects."),
    "spearman_difference_supported_ci_low": Column("rho difference, supported, 95 % low", "",
                                                   "Lower bound of its paired bootstrap."),
    "spearman_difference_supported_ci_high": Column("rho difference, supported, 95 % high",
                                                    "", "Upper bound of its paired bootstrap."),
    # force sweep tables
    "budget": Column("budget", "", "Contact force budget of the metrics: BF (default), B1 (the "
                     "paper's), B3 (docs/metrics.md#budgets)."),
    "q_sec_bf_at_max_n": Column("Q_sec (BF) at the largest force", "N", "Q_sec, BF, at the "
                                "largest squeeze force of the sweep."),
    "plateau_onset_bf_n": Column("plateau onset (BF)", "N", "Plateau onset of Q_sec (BF)."),
    "q_sec_b1_at_max_n": Column("Q_sec (B1) at the largest force", "N", "Q_sec, B1, at the "
                                "largest squeeze force of the sweep."),
    "q_sec_b3_at_max_n": Column("Q_sec (B3) at the largest force", "N", "Q_sec, B3, at the "
                                "largest squeeze force of the sweep."),
    "plateau_onset_b1_n": Column("plateau onset (B1)", "N", "Plateau onset of Q_sec (B1)."),
    "plateau_onset_b3_n": Column("plateau onset (B3)", "N", "Plateau onset of Q_sec (B3)."),
    "reach_m_g_plateau_at_max_force": Column("grasps at the m g plateau", "", "Grasps whose "
                                             "Q_sec reaches its m g r_K cap at the largest "
                                             "force.", digits=0),
    "fraction": Column("fraction", "", "Share of the grasps."),
    # timing tables
    "resolution": Column("resolution", "", "Mesh resolution of the built-in object."),
    "vertex_count_median": Column("vertices (median)", "", "Median vertex count.", digits=0),
    "squeeze_s": Column("squeeze", "s", "Median wall time of the squeeze."),
    "metrics_s": Column("metrics", "s", "Median wall time of the metrics."),
    "metric_total_s": Column("metric total", "s", "Squeeze + metrics (the paper's 'metric')."),
    "metric_s": Column("metric", "s", "Squeeze + metrics (the paper's 'metric')."),
    "ground_truth_grasps": Column("grasps with a ground truth", "", "Grasps whose pickup held.",
                                  digits=0),
    "ground_truth_s": Column("ground truth", "s", "Median wall time of pickup + shake."),
    "ground_truth_cpu_s": Column("ground truth CPU", "s", "Median CPU time of pickup + shake."),
    "simulate_cpu_s": Column("simulation CPU", "s", "Median CPU time of squeeze + shake."),
    "metrics_cpu_s": Column("metrics CPU", "s", "Median CPU time of the metrics."),
    "newton_iterations": Column("Newton iterations", "", "Median Newton iterations.", digits=0),
    # planning experiment tables
    "chosen_by": Column("chosen by", "", "How the executed grasps were chosen: the top k by a "
                        "metric, k at random, or every candidate.", short="chosen by"),
    "level": Column("success test", "", "pickup, or pickup and a shake at the given "
                    "acceleration.", short="test"),
    "success_rate": Column("success rate", "", "Share of the chosen grasps that passed.",
                           short="success"),
    "ci_low": Column("95 % low", "", "Lower bound of the bootstrap interval.", short="low"),
    "ci_high": Column("95 % high", "", "Upper bound of the bootstrap interval.", short="high"),
    "auc": Column("AUC for pickup", "", "Probability that the metric ranks a grasp that held "
                  "the pickup above one that did not (0.5 = chance); mean over objects where "
                  "both outcomes occur.", short="AUC"),
    "auc_objects": Column("objects with an AUC", "", "Objects where both pickup outcomes "
                          "occur.", digits=0),
    # force-space table
    "direction": Column("direction j", "", "Index of the gravity direction (the shake's 16).",
                        digits=0),
    "d_x": Column("d_x", "", "Gravity direction, x component (object frame)."),
    "d_y": Column("d_y", "", "Gravity direction, y component."),
    "d_z": Column("d_z", "", "Gravity direction, z component."),
    "s_star_n": Column("radial load s*(d_j)", "N", "Largest load along d_j the grasp's wrench "
                       "space balances, torque included."),
    "m_g_n": Column("weight m g", "N", "Object weight."),
    "p_int_radius_n": Column("P_int radius", "N", "min(s*(d_j), m g): the radial function of "
                             "P_int = F_sec ∩ m g K16 along d_j."),
    "chosen_peak_von_mises_pa": Column("peak stress, mean of the chosen", "kPa", "Mean over "
                                       "the chosen grasps of their peak von Mises stress at the "
                                       "target force.", scale=1e-3, short="stress"),
    "chosen_max_deformation_m": Column("max deformation, mean of the chosen", "mm", "Mean over "
                                       "the chosen grasps of their largest deformation (rigid "
                                       "motion removed).", scale=1e3, short="deform"),
    "candidates": Column("candidates", "", "Grasp candidates per object.", digits=0),
    # convergence tables
    "quantity": Column("quantity", "", "The per-grasp number compared across resolutions.",
                       short="quantity"),
    "column": Column("column", "", "Its result column (unit in the suffix, SI).",
                     short="column"),
    "behaviour": Column("behaviour", "", "How the three finest values (of the resolutions "
                        "that have one) behave: monotone "
                        "(differences of one sign that shrink, p > 0), diverging (p <= 0), "
                        "oscillating (the differences change sign: scatter), exact (no change) "
                        "or missing.", short="behaviour"),
    "limit": Column("Richardson limit", "", "q3 + (q3 - q2) / ((h2/h3)^p - 1) from the three "
                    "finest resolutions that have values, where they converge monotonically "
                    "(the quantity's unit, SI).", short="limit"),
    "order": Column("observed order p", "", "p from the three resolutions of the limit "
                    "(order_from); NaN unless they converge monotonically.", short="p"),
    "order_from": Column("order from", "", "The three resolutions of the order and the limit: "
                         "the finest at which the quantity has values.", short="from"),
    "limit_error": Column("finest mesh from the limit", "", "|q(finest with a value) / limit "
                          "- 1|.",
                          short="limit.err"),
    "limit_error_median": Column("finest mesh from the limit, median", "", "Median over the "
                                 "grasps of |q(finest) / limit - 1|.", short="limit.err"),
    "order_median": Column("observed order p, median", "", "Median of p (the three finest "
                           "resolutions with values) over the grasps that converge "
                           "monotonically.",
                           short="p"),
    "monotone": Column("monotone", "", "Grasps whose three finest values converge "
                       "monotonically.", digits=0),
    "oscillating": Column("oscillating", "", "Grasps whose three finest values oscillate.",
                          digits=0),
}
"""Column name -> how it is shown. One line per column."""

_BUDGETS = {  # budget tag in column names -> (label, glossary text)
    "bf": ("BF", "budget BF, the default: each contact's cone scaled by sqrt(F_j n_j lambda_i) "
                 "for its finger's total force F_j and n_j contacts, L1 union; mesh-converged "
                 "(docs/metrics.md#default-budget)"),
    "b1": ("B1", _B1 + "; shrinks like F/n with the contact count n"),
    "bn": ("BN", "budget BN: n times B1"),
    "b0": ("B0", "budget B0: unit cones"),
    "b2": ("B2", "budget B2: every cone scaled by the total normal force"),
}


def _budget_columns() -> dict[str, Column]:
    """The metric columns of every budget (the budget is in the name: q_sec_bf_n, q_sec_b1_n;
    ``budget_columns.metric_column``); the plain short headers belong to the default, BF."""
    out = {}
    for tag, (name, text) in _BUDGETS.items():
        dot = "" if tag == "bf" else f".{name}"
        out.update({
            f"q_sec_{tag}_n": Column(f"gravity resistance Q_sec, {name}", "N", "Largest gravity "
                                     f"load the grasp resists in every direction, torque "
                                     f"included ({text}); capped at m g r_K.",
                                     short=f"Q_sec{dot}"),
            f"q_dir_{tag}_n": Column(f"gravity resistance Q_dir, {name}", "N", "Q read along "
                                     "the 16 gravity directions: min_j min(s*(d_j), m g) "
                                     f"({text}).", short=f"Q_dir{dot}"),
            f"q_sec_{tag}_uncapped_n": Column(f"Q_sec uncapped, {name}", "N", "Q_sec without "
                                              "the m g r_K cap: keeps ranking grasps that hold "
                                              "more than their weight.",
                                              short=f"Q_sec{dot}.uncapped"),
            f"q_dir_{tag}_uncapped_n": Column(f"Q_dir uncapped, {name}", "N", "min_j s*(d_j) "
                                              "without the m g cap."),
            f"q_proj_{tag}_n": Column(f"Q_proj, {name}", "N", "Ablation: Q of the force-space "
                                      "projection (ignores torque)."),
            f"q_sec_{tag}_over_weight": Column(f"Q_sec as a fraction of the weight, {name}", "",
                                               f"Q_sec ({name}) / (m g).", short=f"Q/mg{dot}"),
            f"epsilon_{tag}_n": Column(f"epsilon (Ferrari-Canny), {name}", "N", "Radius of the "
                                       "largest ball around the origin inside the grasp wrench "
                                       f"space ({text}); 0 without force closure.",
                                       short=f"eps{dot}"),
            f"volume_{tag}_n6": Column(f"GWS volume, {name}", "N^6", "6D volume of the grasp "
                                       f"wrench space ({text}).", short=f"vol{dot}"),
        })
    return out


COLUMNS.update(_budget_columns())

PATTERNS: tuple[tuple[re.Pattern[str], Column], ...] = (
    (re.compile(r"radial_load_\d\d_n"), Column("radial load s*(d_j)", "N", "Largest load along "
                                               "gravity direction j the grasp resists.")),
    (re.compile(r"failure_accel_\d\d_m_s2"), Column("failure acceleration, direction j",
                                                    "m/s^2", "Shake ground truth along one "
                                                    "direction.")),
    (re.compile(r"\d+(\.\d+)?_n"), Column("normalised quality at this total squeeze force", "",
                                          "Force sweep: mean min-max normalised quality.")),
    (re.compile(r"patch_centre_[01]_[xyz]_m"), Column("patch centre", "mm", "Force-weighted "
                                                      "mean of a finger's contact points "
                                                      "(object frame).", scale=1e3)),
    (re.compile(r"success_pickup"), Column("success at pickup", "", "Share of the chosen "
                                           "grasps whose pickup held [95 % bootstrap "
                                           "interval].", short="pickup")),
)
"""Families of columns (numbered directions, force levels) shown alike."""

_SHAKE_SUCCESS = re.compile(r"success_shake_(?P<level>[0-9.]+)_m_s2")


def _shake_success(level: str) -> Column:
    return Column(f"success at shake {level} m/s^2", "", "Share of the chosen grasps whose "
                  f"pickup held and whose linear instability is at least {level} m/s^2 "
                  "[95 % bootstrap interval].", short=f"shake {level}")

SUFFIX_UNITS = (("_m_s2", "m/s^2"), ("_n6", "N^6"), ("_pa", "Pa"), ("_kg", "kg"), ("_j", "J"),
                ("_n", "N"), ("_m", "m"), ("_s", "s"))
"""Unit of a column without an entry, from its name's suffix (longest first)."""


_RESOLUTION = r"(coarse|medium|fine|timing)"
_CONVERGENCE = (  # the convergence tables' columns named after resolutions
    (re.compile(rf"at_{_RESOLUTION}"), lambda m: Column(
        f"at {m[1]}", "", f"The quantity on the {m[1]} mesh (its unit, SI).", short=m[1])),
    (re.compile(rf"change_{_RESOLUTION}_to_{_RESOLUTION}"), lambda m: Column(
        f"relative change {m[1]} -> {m[2]}", "", f"(q_{m[2]} - q_{m[1]}) / |q_{m[1]}|.",
        short=f"{m[1][0]}->{m[2][0]}")),
    (re.compile(rf"change_{_RESOLUTION}_to_{_RESOLUTION}_(median|max)"), lambda m: Column(
        f"|relative change| {m[1]} -> {m[2]}, {m[3]}", "", f"{m[3].capitalize()} over the "
        f"grasps of |q_{m[2]} - q_{m[1]}| / |q_{m[1]}|.", short=f"{m[1][0]}->{m[2][0]}.{m[3]}")),
    (re.compile(rf"order_{_RESOLUTION}_{_RESOLUTION}_{_RESOLUTION}"), lambda m: Column(
        f"observed order p ({m[1]}, {m[2]}, {m[3]})", "", "Root of (h1^p - h2^p) / (h2^p - "
        "h3^p) = (q1 - q2) / (q2 - q3) for these three resolutions.",
        short=f"p.{m[1][0]}{m[2][0]}{m[3][0]}")),
    (re.compile(rf"offset_{_RESOLUTION}_m"), lambda m: Column(
        f"patch centre offset, {m[1]}", "mm", f"Largest distance of a finger's force-weighted "
        f"patch centre on the {m[1]} mesh from the finest mesh's.", scale=1e3,
        short=f"offset.{m[1]}")),
)


def column(name: str) -> Column:
    """How column ``name`` is shown (an entry, a family, or a fallback from the suffix)."""
    if name in COLUMNS:
        return COLUMNS[name]
    for pattern, entry in PATTERNS:
        if pattern.fullmatch(name):
            return entry
    match = _SHAKE_SUCCESS.fullmatch(name)
    if match:
        return _shake_success(match["level"])
    for pattern, make in _CONVERGENCE:
        match = pattern.fullmatch(name)
        if match:
            return make(match)
    unit = next((u for suffix, u in SUFFIX_UNITS if name.endswith(suffix)), "")
    return Column(name, unit, "(no description yet)")


def heading(name: str) -> str:
    """``label [unit]`` of a column."""
    return column(name).heading


def is_missing(value: Any) -> bool:
    """None, or a float NaN."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def format_value(name: str, value: Any) -> str:
    """A cell as shown: in the display unit, ``digits`` significant digits, '-' if missing."""
    if is_missing(value):
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        entry = column(name)
        shown = value * entry.scale
        if entry.digits == 0:
            return f"{shown:.0f}"
        if math.isinf(shown):
            return "inf" if shown > 0 else "-inf"
        return f"{shown:.{entry.digits}g}"
    if isinstance(value, list | tuple):
        return " ".join(format_value(name, v) for v in value)
    return str(value)


def glossary(names: Iterable[str]) -> list[dict[str, str]]:
    """Glossary rows (column, label, unit, meaning) of the given column names, in order, once
    each; numbered families appear once."""
    rows: list[dict[str, str]] = []
    seen: set[str] = set()
    for name in names:
        entry = column(name)
        key = entry.label if entry not in COLUMNS.values() else name
        if key in seen:
            continue
        seen.add(key)
        rows.append({"column": name, "label": entry.label, "unit": entry.unit or "-",
                     "meaning": entry.meaning})
    return rows


def strict(value: Any) -> Any:
    """A JSON-ready copy with every non-finite float as None (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    return value


def text_table(rows: Sequence[Mapping[str, Any]], *, indent: str = "  ",
               skip: Iterable[str] = ()) -> list[str]:
    """A fixed-width text table of ``rows`` (short headers, display units, each column once;
    columns without any value left out) followed by one legend line that spells out every
    header with its unit."""
    skipped = set(skip)
    names = [n for n in dict.fromkeys(k for row in rows for k in row)
             if n not in skipped and not any(isinstance(r.get(n), list | dict) for r in rows)
             and not all(is_missing(r.get(n)) for r in rows)]  # a column of '-' says nothing
    if not rows or not names:
        return []
    headers = [column(n).short or column(n).label for n in names]
    cells = [[format_value(n, row.get(n)) for n in names] for row in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(headers)]
    lines = [indent + "  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))]
    lines += [indent + "  ".join(c.ljust(w) for c, w in zip(cell, widths, strict=True))
              for cell in cells]
    legend = [f"{h} = {column(n).heading}" for n, h in zip(names, headers, strict=True)
              if h != column(n).heading]
    if legend:
        lines.append(indent + "legend: " + "; ".join(legend))
    return [line.rstrip() for line in lines]
