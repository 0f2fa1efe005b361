"""How far the Delft (DSYHS) regressions are from real tank data.

1. Sysser 1 (DSYHS model, 11 speeds, upright): total resistance against friction
   (ITTC-1957 on 0.7 LWL, 1 + k = 1, the DSYHS convention) plus each upright regression.
2. The 308 UCI runs (22 DSYHS hulls x 14 Fn): Rr/(rho g Vc) against each regression. The UCI
   set gives only LCB, Cp, L/V^(1/3), B/T and L/B; the waterplane area (Cw = 0.73), the
   midship coefficient (Cm = 0.65), LCF (LCB + 2 % LWL aft) and the wetted area (DSYHS
   formula) are assumed, as stated. These hulls are the regressions' own training series.

Run: python benchmarks/bench_delft.py  (prints the error tables)
"""

from __future__ import annotations

import io

import numpy as np
import pandas as pd

from carene.data import read_text
from carene.fits.friction import ittc1957
from carene.fits.water import GRAVITY
from carene.sim.delft import upright_residuary

RHO, NU = 999.1, 1.1386e-6     # fresh water, 15 °C (the data do not give the temperature)


def sysser():
    d = pd.read_csv(io.StringIO(read_text("dsyhs_sysser01_upright_towing_resistance.csv")))
    vc, lwl, bwl, tc, sc, aw = 0.0376136, 1.6, 0.5072, 0.12704, 0.642534, 0.558566
    lcb, lcf, cp = 0.53664, 0.55328, 0.5644135025
    cm = vc / (cp * lwl) / (bwl * tc)
    v = d["V_m_per_s"].to_numpy()
    fn = v / np.sqrt(GRAVITY * lwl)
    rf = 0.5 * RHO * v**2 * sc * ittc1957(v * 0.7 * lwl / NU)
    rows = []
    for method in ("kk2008", "ks1998"):
        rr = upright_residuary(fn, lwl, bwl, tc, vc, cp, cm, lcb, lcf, aw, sc, method) * RHO * GRAVITY * vc
        pred = rf + rr
        rel = (pred - d["Rt_N"]) / d["Rt_N"]
        inside = fn >= 0.2
        rows.append({"regression": method, "points": int(inside.sum()),
                     "mean |rel. error| %": 100 * np.abs(rel[inside]).mean(),
                     "max |rel. error| %": 100 * np.abs(rel[inside]).max(),
                     "mean |rel. error| % (all 11)": 100 * np.abs(rel).mean()})
    return pd.DataFrame(rows), pd.DataFrame({"V_mps": v, "Fn": fn.round(3), "Rt_N": d["Rt_N"],
                                             "kk2008_N": (rf + upright_residuary(
                                                 fn, lwl, bwl, tc, vc, cp, cm, lcb, lcf, aw, sc,
                                                 "kk2008") * RHO * GRAVITY * vc).round(3)})


def uci():
    d = pd.read_csv(io.StringIO(read_text("dsyhs_uci_yacht_hydrodynamics.csv")))
    lwl = 10.0
    l_b, b_t, l_v = d["lwl_over_bwl"], d["bwl_over_tc"], d["lwl_over_disp13"]
    bwl = lwl / l_b
    tc = bwl / b_t
    vc = (lwl / l_v) ** 3
    cp = d["cp"]
    cm = 0.65
    lcb = 0.5 - d["lcb"] / 100.0                 # % LWL from midship, negative aft
    lcf = lcb + 0.02
    aw = 0.73 * lwl * bwl
    sc = (1.97 + 0.171 * b_t) * (0.65 / cm) ** (1 / 3) * np.sqrt(vc * lwl)
    rows = []
    data = d["rr_per_weight_x1000"].to_numpy()
    for method in ("kk2008", "ks1998"):
        pred = 1000 * upright_residuary(d["froude"].to_numpy(), lwl, bwl, tc, vc, cp, cm, lcb, lcf,
                                        aw, sc, method)
        err = pred - data
        big = data > 1.0
        rows.append({"regression": method, "runs": len(d),
                     "rms error (x1e-3)": float(np.sqrt(np.mean(err**2))),
                     "mean |rel. error| % (Rr > 1e-3)": float(100 * np.mean(np.abs(err[big]) / data[big])),
                     "R^2": float(1 - np.sum(err**2) / np.sum((data - data.mean()) ** 2))})
    return pd.DataFrame(rows)


def main() -> None:
    pd.set_option("display.width", 160)
    table, detail = sysser()
    print("Sysser 1 upright towing test against friction (ITTC-57, 0.7 LWL) + regression, Fn >= 0.2")
    print(table.round(2).to_string(index=False))
    print(detail.to_string(index=False))
    print()
    print("UCI DSYHS set (308 runs), Rr/(rho g Vc) x 1000 against the regressions "
          "(Cw, Cm, LCF assumed: see the module notes)")
    print(uci().round(3).to_string(index=False))


if __name__ == "__main__":
    main()
