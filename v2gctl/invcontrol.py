"""OpenDSS's own Volt-Var (a PVSystem under ``InvControl``) at one bus: an independent reference
for the ``droop`` controller's curve, built from OpenDSS's elements rather than ours (the tests
and ``docs/droop_table.py`` compare the two)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def volt_var_reference(master: Path, lam: float, p_kw: float) -> tuple[float, float, float]:
    """P (kW), Q (kvar) and bus-890 phase-mean voltage (pu) of a 640 kVA PVSystem at 890
    delivering ``p_kw`` under ``InvControl mode=VOLTVAR`` with the paper's curve, the
    regulators off and loads at multiplier ``lam``."""
    import opendssdirect

    dss = opendssdirect.NewContext()  # a throwaway reference, not an engine: never recompiled
    dss.Basic.AllowChangeDir(False)
    dss.Text.Command(f'compile "{master}"')
    for name in dss.RegControls.AllNames():
        dss.Text.Command(f"RegControl.{name}.enabled=no")
    for cmd in (
        "set controlmode=static maxiterations=100 maxcontroliter=200",
        "New XYCurve.vv npts=4 xarray=[0.90 0.98 1.02 1.10] yarray=[1 0 0 -1]",
        f"New PVSystem.hub bus1=890 phases=3 kV=4.16 kVA=640 Pmpp=500 irradiance={p_kw / 500}"
        " kvarMax=400 kvarMaxAbs=400 %cutin=0 %cutout=0 varFollowInverter=no",
        "New InvControl.vv DERList=[PVSystem.hub] mode=VOLTVAR vvc_curve1=vv"
        " RefReactivePower=VARMAX voltage_curvex_ref=rated",
        f"set loadmult={lam}",
    ):
        dss.Text.Command(cmd)
    dss.Solution.Solve()
    if not dss.Solution.Converged():
        raise RuntimeError(f"the InvControl reference did not converge at λ {lam}")
    dss.Circuit.SetActiveElement("PVSystem.hub")
    powers = dss.CktElement.Powers()
    dss.Circuit.SetActiveBus("890")
    return -sum(powers[0:6:2]), -sum(powers[1:6:2]), float(np.mean(dss.Bus.puVmagAngle()[0::2]))


def flat_profile(path: Path, lam: float) -> Path:
    """A day profile file with load multiplier ``lam`` and V2G active in every hour."""
    rows = "".join(f"{h},{lam},1,1\n" for h in range(24))
    path.write_text("hour,load_multiplier,participation,v2g_active\n" + rows, encoding="utf-8")
    return path
