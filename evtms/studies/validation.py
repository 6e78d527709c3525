"""Parity of the evtms heat-pump model against TESPy.

The paper validates its heat pump against 89 laboratory points (Fig. 2C-H:
refrigerant mass flow, condensing temperature, compressor outlet enthalpy,
compressor power).  Those data are not published, so the model is checked
here against an independent implementation of the same cycle in TESPy
(imported lazily; a validation-only dependency):

* cycle parity - TESPy cycle closer, evaporator, compressor with isentropic
  efficiency, condenser, valve; evaporating/condensing saturation pressures,
  superheat, subcooling, isentropic efficiency and heat duty imposed from
  the evtms operating point.  Compared: mass flow, discharge enthalpy,
  compressor power, heating COP.
* condenser parity - the cabin condenser replaced by TESPy's zone-wise
  (moving-boundary) counter-flow heat exchanger with the same UA, air inlet
  state and duty; TESPy then finds the condensing pressure.  Compared:
  condensing temperature.  evtms lumps the desuperheating and subcooling
  zones into one constant-temperature zone (Eq. 25), so this comparison
  measures a modelling simplification, not a property error.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.components.cabin import h_exterior_watts_per_square_meter_kelvin
from evtms.components.fluids import KELVIN
from evtms.components.heat_pump import CompressorParameters, HeatPumpParameters, heating_step
from evtms.components.refrigerant import cycle_point

__all__ = ["TespyCycle", "tespy_parity", "max_relative_errors", "temp_cond_difference_kelvin",
           "PARITY_QUANTITIES", "BOOKKEEPING_QUANTITIES", "parity_summary", "parked_summary"]


#: (column stem, axis label) of the parity panels.
PARITY_QUANTITIES = (
    ("mass_flow_kilograms_per_second", "refrigerant mass flow [g/s]"),
    ("temp_cond_celsius", "condensing temperature [°C]"),
    ("h_discharge_kilojoules_per_kilogram", "compressor outlet enthalpy [kJ/kg]"),
    ("pwr_compressor_watts", "compressor power [W]"),
    ("cop_heating", "heating COP [–]"),
)

#: Quantities that agree by construction: both sides evaluate the same CoolProp states.
BOOKKEEPING_QUANTITIES = ("mass_flow_kilograms_per_second", "h_discharge_kilojoules_per_kilogram",
                          "pwr_compressor_watts", "cop_heating")


class TespyCycle:
    """Simple R134a cycle in TESPy with imposed saturation pressures.

    The network is built once and re-solved for each point.
    """

    def __init__(self) -> None:
        from tespy.components import Compressor, CycleCloser, SimpleHeatExchanger, Valve
        from tespy.connections import Connection
        from tespy.networks import Network

        self.nw = Network(iterinfo=False)
        cc = CycleCloser("cycle closer")
        self.evap = SimpleHeatExchanger("evaporator")
        self.comp = Compressor("compressor")
        self.cond = SimpleHeatExchanger("condenser")
        valve = Valve("valve")
        self.c1 = Connection(cc, "out1", self.evap, "in1", label="valve-evap")
        self.c2 = Connection(self.evap, "out1", self.comp, "in1", label="suction")
        self.c3 = Connection(self.comp, "out1", self.cond, "in1", label="discharge")
        self.c4 = Connection(self.cond, "out1", valve, "in1", label="liquid")
        self.c5 = Connection(valve, "out1", cc, "in1", label="valve-out")
        self.nw.add_conns(self.c1, self.c2, self.c3, self.c4, self.c5)
        self.evap.set_attr(pr=1)
        self.cond.set_attr(pr=1)

    def solve(self, p_evap_pa, p_cond_pa, superheat_k, subcool_k, eta_is, q_cond_watts) -> dict:
        """Solve the cycle; SI results (mass flow, enthalpies, power, COPs)."""
        self.c2.set_attr(fluid={"R134a": 1.0}, p=p_evap_pa, td_dew=superheat_k)
        self.c4.set_attr(p=p_cond_pa, td_bubble=subcool_k)
        self.comp.set_attr(eta_s=eta_is)
        self.cond.set_attr(Q=-abs(q_cond_watts))
        self.nw.solve("design")
        m = self.c2.m.val_SI
        pwr = self.comp.P.val_SI
        q_e = self.evap.Q.val_SI
        return {
            "mass_flow_kilograms_per_second": m,
            "h_suction_j_per_kg": self.c2.h.val_SI,
            "h_discharge_j_per_kg": self.c3.h.val_SI,
            "h_liquid_j_per_kg": self.c4.h.val_SI,
            "pwr_compressor_watts": pwr,
            "w_comp_j_per_kg": pwr / m,
            "cop_heating": abs(q_cond_watts) / pwr,
            "cop_cooling": q_e / pwr,
        }


class _TespyCondenser:
    """Cycle with a zone-wise UA cabin condenser (air side explicit)."""

    def __init__(self) -> None:
        from tespy.components import (Compressor, CycleCloser, MovingBoundaryHeatExchanger, SimpleHeatExchanger,
                                      Sink, Source, Valve)
        from tespy.connections import Connection
        from tespy.networks import Network

        self.nw = Network(iterinfo=False)
        cc = CycleCloser("cycle closer")
        self.evap = SimpleHeatExchanger("evaporator")
        self.comp = Compressor("compressor")
        self.cond = MovingBoundaryHeatExchanger("cabin condenser")
        valve = Valve("valve")
        air_in, air_out = Source("air in"), Sink("air out")
        self.c2 = Connection(self.evap, "out1", self.comp, "in1", label="suction")
        self.c3 = Connection(self.comp, "out1", self.cond, "in1", label="discharge")
        self.c4 = Connection(self.cond, "out1", valve, "in1", label="liquid")
        self.a1 = Connection(air_in, "out1", self.cond, "in2", label="air in")
        self.a2 = Connection(self.cond, "out2", air_out, "in1", label="air out")
        self.nw.add_conns(
            Connection(cc, "out1", self.evap, "in1", label="valve-evap"), self.c2, self.c3, self.c4,
            Connection(valve, "out1", cc, "in1", label="valve-out"), self.a1, self.a2,
        )
        self.evap.set_attr(pr=1)
        self.cond.set_attr(pr1=1, pr2=1)

    def solve(self, p_evap_pa, p_cond_guess_pa, superheat_k, subcool_k, eta_is, q_cond_watts,
              ua_watts_per_kelvin, temp_air_in_celsius, mass_flow_air_kilograms_per_second) -> dict:
        self.c2.set_attr(fluid={"R134a": 1.0}, p=p_evap_pa, td_dew=superheat_k)
        self.a1.set_attr(fluid={"air": 1.0}, T=temp_air_in_celsius + KELVIN, p=101325.0,
                         m=mass_flow_air_kilograms_per_second)
        self.comp.set_attr(eta_s=eta_is)
        # start from the imposed-pressure solution, then free the pressure and impose UA
        self.c4.set_attr(p=p_cond_guess_pa, td_bubble=subcool_k)
        self.cond.set_attr(Q=-abs(q_cond_watts), UA=None)
        self.nw.solve("design")
        self.c4.set_attr(p=None)
        self.cond.set_attr(UA=ua_watts_per_kelvin)
        self.nw.solve("design")
        import CoolProp

        a = CoolProp.AbstractState("HEOS", "R134a")
        a.update(CoolProp.PQ_INPUTS, self.c4.p.val_SI, 0.0)
        return {"temp_cond_celsius": a.T() - KELVIN, "p_cond_pa": self.c4.p.val_SI,
                "pwr_compressor_watts": self.comp.P.val_SI}


def _operating_points(n_points: int):
    q = (1500.0, 2500.0, 3500.0, 4500.0)
    t_in = (-5.0, 10.0, 20.0)
    t_amb = (-15.0, -5.0, 5.0)
    pts = list(itertools.product(q, t_in, t_amb))
    # spread the selection over the whole grid
    if n_points >= len(pts):
        return pts
    step = len(pts) / n_points
    return [pts[int(k * step)] for k in range(n_points)]


def tespy_parity(
    n_points: int = 24,
    mass_flow_air_kilograms_per_second: float = 0.12,
    params: HeatPumpParameters | None = None,
    comp: CompressorParameters | None = None,
) -> pd.DataFrame:
    """Compare evtms heating operating points with TESPy (cf. paper Fig. 2C-F).

    Operating points: S0 heating (:func:`evtms.components.heat_pump.heating_step`,
    exact property path) over supply heat 1.5-4.5 kW, air inlet -5...20 degC
    and ambient -15...5 degC.  For each point the evtms evaporating pressure,
    condensing pressure, isentropic efficiency and duty are imposed on the
    TESPy cycle (:class:`TespyCycle`); the condensing temperature is compared
    with TESPy's zone-wise UA condenser (module docstring).

    Returns
    -------
    pandas.DataFrame
        One row per point with operating conditions and, for each quantity
        in :data:`PARITY_QUANTITIES`, columns ``<stem>_evtms`` and
        ``<stem>_tespy``.  Points TESPy fails to solve are dropped.
    """
    params = params or HeatPumpParameters()
    comp = comp or CompressorParameters()
    cyc = TespyCycle()
    cond = _TespyCondenser()
    rows = []
    for q, t_in, t_amb in _operating_points(int(n_points)):
        s = heating_step(q, t_in, mass_flow_air_kilograms_per_second, t_amb, "air",
                         params=params, comp=comp, exact=True)
        cp = cycle_point(s.temp_evap_celsius, s.temp_cond_celsius, params.superheat_kelvin,
                         params.subcool_kelvin, s.eta_is)
        try:
            t = cyc.solve(s.p_evap_pa, s.p_cond_pa, params.superheat_kelvin, params.subcool_kelvin,
                          s.eta_is, s.q_cond_watts)
            tc = cond.solve(s.p_evap_pa, s.p_cond_pa, params.superheat_kelvin, params.subcool_kelvin,
                            s.eta_is, s.q_cond_watts, params.ua_cabin_condenser_watts_per_kelvin,
                            t_in, mass_flow_air_kilograms_per_second)
        except Exception:  # a non-converged TESPy point is not an evtms result
            continue
        rows.append({
            "q_supply_watts": q, "temp_air_in_celsius": t_in, "temp_amb_celsius": t_amb,
            "temp_evap_celsius": s.temp_evap_celsius, "eta_is": s.eta_is, "limited": s.limited,
            "mass_flow_kilograms_per_second_evtms": s.mass_flow_kilograms_per_second,
            "mass_flow_kilograms_per_second_tespy": t["mass_flow_kilograms_per_second"],
            "temp_cond_celsius_evtms": s.temp_cond_celsius,
            "temp_cond_celsius_tespy": tc["temp_cond_celsius"],
            "h_discharge_kilojoules_per_kilogram_evtms": cp["h_discharge_j_per_kg"] / 1e3,
            "h_discharge_kilojoules_per_kilogram_tespy": t["h_discharge_j_per_kg"] / 1e3,
            "pwr_compressor_watts_evtms": s.pwr_compressor_watts,
            "pwr_compressor_watts_tespy": t["pwr_compressor_watts"],
            "cop_heating_evtms": s.cop,
            "cop_heating_tespy": t["cop_heating"],
        })
    return pd.DataFrame(rows)


def max_relative_errors(df: pd.DataFrame) -> dict:
    """Maximum |evtms/TESPy - 1| per parity quantity (temperatures in kelvin)."""
    out = {}
    for stem, _ in PARITY_QUANTITIES:
        a, b = df[f"{stem}_evtms"], df[f"{stem}_tespy"]
        if stem.startswith("temp_"):
            a, b = a + KELVIN, b + KELVIN
        out[stem] = float(((a - b) / b).abs().max()) if len(df) else math.nan
    return out


def temp_cond_difference_kelvin(df: pd.DataFrame) -> pd.Series:
    """Condensing temperature of evtms minus TESPy's moving-boundary condenser, K."""
    return df["temp_cond_celsius_evtms"] - df["temp_cond_celsius_tespy"]


def parity_summary(df: pd.DataFrame) -> pd.DataFrame:
    """The TESPy comparison in a few numbers (one column ``value``).

    Rows: operating points compared, the largest relative difference of the
    bookkeeping quantities (mass flow, discharge enthalpy, compressor power,
    COP: the same CoolProp states on both sides, so round-off), and the
    condensing temperature of evtms's single-zone condenser against TESPy's
    moving-boundary one (mean and largest difference in K, largest relative
    difference in kelvin, and the correlation of the difference with the heat
    duty).
    """
    errors = max_relative_errors(df)
    dt = temp_cond_difference_kelvin(df)
    duty = df["q_supply_watts"] if "q_supply_watts" in df else None
    rows = {
        "operating points": float(len(df)),
        "largest relative difference, bookkeeping quantities": max(errors[k] for k in BOOKKEEPING_QUANTITIES),
        "condensing temperature, evtms − TESPy, mean (K)": float(dt.mean()),
        "condensing temperature, largest |evtms − TESPy| (K)": float(dt.abs().max()),
        "condensing temperature, largest relative difference in kelvin": errors["temp_cond_celsius"],
    }
    if duty is not None:
        rows["correlation of the difference with the heat duty"] = float(np.corrcoef(duty, dt)[0, 1])
    return pd.Series(rows, name="value").to_frame()


def parked_summary(parked: pd.DataFrame, boundary: pd.DataFrame) -> pd.DataFrame:
    """Start and end of the parked-car run beside the paper's reported cabin temperatures (Fig. 2B).

    Rows: cabin air, shell, interior mass and ambient at the start and the
    end (°C), the peak direct irradiance on the horizontal (W/m²) and the
    exterior convection coefficient at standstill (Eq. 6, W/(m² K));
    columns ``paper`` (as stated, or empty) and ``evtms``.
    """
    start, end = parked.iloc[0], parked.iloc[-1]
    rows = [("cabin air, start (°C)", paper.get("temp_cabin_parked_start_celsius"), start["temp_cabin_celsius"]),
            ("cabin air, end (°C)", paper.get("temp_cabin_parked_end_celsius"), end["temp_cabin_celsius"]),
            ("cabin air, end − paper's end (K)", None,
             end["temp_cabin_celsius"] - paper.value("temp_cabin_parked_end_celsius")),
            ("shell, end (°C)", None, end["temp_shell_celsius"]),
            ("interior mass, end (°C)", None, end["temp_interior_celsius"]),
            ("ambient, start (°C)", None, start["temp_amb_celsius"]),
            ("ambient, end (°C)", None, end["temp_amb_celsius"]),
            ("peak direct irradiance on the horizontal (W/m²)", None,
             boundary["solar_direct_watts_per_square_meter"].max()),
            ("exterior convection at standstill (W/(m² K))", None, h_exterior_watts_per_square_meter_kelvin(0.0))]
    return paper.comparison(rows)
