"""The paper's published results (Tables I and II) as data, and when a scenario is the paper's.

Transcribed from ``v2g-voltage-regulation.tex``: Table I (``tab:single_hub_summary``, one hub
at bus 890) and Table II (``tab:multi_hub_summary``, five hubs at 890, 844, 832, 830, 860).
Each row is keyed by the scenario it describes: the hub set, the profile, the controller (as
registered in v2gctl: ``none`` for the baseline, ``sac`` for RL, ``droop``) and whether the EV
constraints were on. Readings the paper leaves to the reader are stated on each row
(:attr:`PaperRow.note`) and in ``docs/reproduction.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from v2gctl.hubs import DEFAULT_P_MAX_KW, DEFAULT_Q_MAX_KVAR, PAPER_FIVE_HUBS, PAPER_SINGLE_HUB

PAPER_FILE = "v2g-voltage-regulation.tex"
#: The four figures of a row, named as in every v2gctl summary.
FIGURES = ("mean", "min", "max", "violation_hours")
PAPER_PROFILES = ("mild", "aggressive")
PAPER_FEEDERS = ("ieee34",)


@dataclass(frozen=True)
class PaperRow:
    """One published row: where it is in the paper, what scenario it is, what it reports."""

    table: str
    label: str
    row: str
    hubs: tuple[str, ...]
    profile: str
    controller: str
    #: ``None``: the row holds whether the constraints are on or off (no control: no EV acts).
    ev_constraints: bool | None
    mean: float
    min: float
    max: float
    violation_hours: int
    note: str = ""

    def figures(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in FIGURES}

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["hubs"] = list(self.hubs)
        return d


_BASELINE_NOTE = "no control: the EV constraints do not change the feeder"
_COORD_NOTE = (
    "the paper assumes 'sufficient EV capacity at each hub' for the multi-hub case: read as "
    "EV constraints off"
)


def _table(
    table: str,
    label: str,
    hubs: tuple[str, ...],
    rows: list[tuple[str, str, bool | None, tuple[float, ...], tuple[float, ...], str]],
) -> tuple[PaperRow, ...]:
    out = []
    for row, controller, ev, mild, aggressive, note in rows:
        for profile, (mean, vmin, vmax, viol) in (("mild", mild), ("aggressive", aggressive)):
            out.append(
                PaperRow(
                    table,
                    label,
                    row,
                    hubs,
                    profile,
                    controller,
                    ev,
                    mean,
                    vmin,
                    vmax,
                    int(viol),
                    note,
                )
            )
    return tuple(out)


#: Table I, single hub at bus 890: (row, controller, EV constraints, mild, aggressive, note).
TABLE_I = _table(
    "I",
    "tab:single_hub_summary",
    PAPER_SINGLE_HUB,
    [
        ("Baseline", "none", None, (0.963, 0.907, 1.048, 13), (0.883, 0.807, 1.017, 17),
         _BASELINE_NOTE),
        ("RL (no EV)", "sac", False, (0.989, 0.942, 1.048, 6), (0.896, 0.812, 1.017, 17), ""),
        ("Droop (no EV)", "droop", False, (0.987, 0.943, 1.048, 6), (0.898, 0.821, 1.017, 17),
         ""),
        ("RL (EV-constr.)", "sac", True, (0.969, 0.910, 1.048, 12), (0.888, 0.810, 1.017, 17),
         ""),
        ("Droop (EV-constr.)", "droop", True, (0.972, 0.908, 1.048, 11),
         (0.889, 0.807, 1.017, 17), ""),
    ],
)  # fmt: skip

#: Table II, five hubs at 890, 844, 832, 830, 860.
TABLE_II = _table(
    "II",
    "tab:multi_hub_summary",
    PAPER_FIVE_HUBS,
    [
        ("Baseline", "none", None, (0.963, 0.907, 1.048, 13), (0.883, 0.807, 1.017, 17),
         _BASELINE_NOTE),
        ("RL (coord.)", "sac", False, (1.025, 1.007, 1.048, 0), (0.949, 0.903, 1.017, 15),
         _COORD_NOTE),
        ("Droop (coord.)", "droop", False, (1.024, 1.004, 1.048, 0), (0.998, 0.940, 1.035, 2),
         _COORD_NOTE),
    ],
)  # fmt: skip

PAPER_ROWS: tuple[PaperRow, ...] = TABLE_I + TABLE_II


def paper_controller(name: str) -> str:
    """The paper's controller a registered one stands for: ``none``, ``sac``, ``droop`` or ``""``.

    Variants named ``droop-...`` or ``sac-...`` (``droop-coord``, say) are readings of the same
    published row, so each is compared with it.
    """
    family = name.lower().split("-")[0]
    return family if family in ("none", "sac", "droop") else ""


def paper_row(
    hubs: tuple[str, ...] | list[str], profile: str, controller: str, ev_constraints: bool
) -> PaperRow | None:
    """The published row for this scenario key, or ``None`` where the paper has none."""
    hub_set = {str(h).lower() for h in hubs}
    controller = paper_controller(controller)
    for row in PAPER_ROWS:
        if (
            {h.lower() for h in row.hubs} == hub_set
            and row.profile == profile.lower()
            and controller
            and row.controller == controller
            and (row.ev_constraints is None or row.ev_constraints == bool(ev_constraints))
        ):
            return row
    return None


def is_paper_scenario(scenario: Any) -> bool:
    """Whether a :class:`~v2gctl.simulation.Scenario` is one the paper reports.

    The shipped IEEE 34-bus feeder with the paper's setup (regulator taps at neutral, no load
    scaling), a shipped ``mild`` or ``aggressive`` profile by name, the paper's hub set (890,
    or 890, 844, 832, 830, 860 in any order) at the paper's ratings (500 kW, 400 kvar), and for
    EV-constrained runs the shipped default fleet. The generator voltage model
    (``hub_vminpu``) and the seed are ours to choose and do not disqualify a scenario.
    """
    hubs = {h.lower() for h in scenario.hubs}
    return (
        str(scenario.feeder).lower() in PAPER_FEEDERS
        and str(scenario.profile).lower() in PAPER_PROFILES
        and hubs in ({*PAPER_SINGLE_HUB}, {*PAPER_FIVE_HUBS})
        and scenario.p_max_kw == DEFAULT_P_MAX_KW
        and scenario.q_max_kvar == DEFAULT_Q_MAX_KVAR
        and not scenario.regulators
        and scenario.load_scale == 1.0
        and (not scenario.ev_constraints or scenario.fleet == "default")
    )


def paper_row_for(scenario: Any, controller: str) -> PaperRow | None:
    """The published row beside a run of ``controller`` on ``scenario``, if the paper has one."""
    if not is_paper_scenario(scenario):
        return None
    return paper_row(scenario.hubs, scenario.profile, controller, scenario.ev_constraints)


def difference(ours: dict[str, Any], paper: PaperRow) -> dict[str, float]:
    """Ours minus the paper's, for the four figures (voltages rounded to 1e-4 pu)."""
    out: dict[str, float] = {}
    for key in FIGURES:
        delta = float(ours[key]) - float(getattr(paper, key))
        out[key] = round(delta) if key == "violation_hours" else round(delta, 4)
    return out
