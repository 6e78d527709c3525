"""Three-node cabin thermal model: shell, interior mass and cabin air.

Implements Eqs. (1)-(11) of Zhao, Mohebi & Wang (2025):

* cabin shell, Eqs. (1)-(5): solar gain on the sunlit opaque area, exterior
  convection with the speed-dependent coefficient of Eq. (6), long-wave
  radiation exchange with the interior mass and free convection with the
  cabin air;
* interior mass (seats, dashboard, trim), Eqs. (7)-(9): solar gain through
  the glazing, convection with the cabin air and radiation with the shell;
* cabin air, Eqs. (10)-(11): convection with shell and interior mass,
  occupants, electronics, fresh-air ventilation and the HVAC supply air.

Sign convention: every heat flow returned by :func:`cabin_step` is positive
when it heats the node that receives it.  Eq. (9) is written in the paper as
the heat leaving the interior mass, ``h A (T_m - T_cab)``; here the same
exchange appears twice, once as ``load_interior_mass`` (into the air) and
once as ``q_interior_convection`` (into the interior mass, the negative).

Numerical scheme (time step ``dt``):

1. the air node is integrated implicitly (backward Euler).  It is linear in
   the new air temperature once shell and interior temperatures are frozen,
   so the update is a closed-form division; it is unconditionally stable for
   any supply-air flow;
2. shell and interior mass are then integrated explicitly (forward Euler),
   using the *new* air temperature for their convective exchange with the air
   and the old temperatures for radiation and exterior convection.

With this ordering the convective flow leaving the air equals the flow
entering the shell (and interior) exactly, and ``C (T_new - T_old)`` equals
the sum of the returned flows times ``dt`` for each node to round-off.

The step functions are compiled (:mod:`evtms.core.jit`); they take plain floats
and the constants read once with :meth:`CabinParameters.constants`.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from evtms.core.jit import njit
from evtms.components.control import MODE_COOLING, MODE_HEATING, MODE_IDLE, MODE_VENTILATION
from evtms.components.fluids import FluidParameters
from evtms.core.parameters import ParameterSet, param

__all__ = [
    "STEFAN_BOLTZMANN_WATTS_PER_SQUARE_METER_KELVIN4",
    "CabinParameters",
    "CabinConstants",
    "CABIN_STEP_FIELDS",
    "CabinStep",
    "ClimateState",
    "climate_state_initial",
    "ClimateCommand",
    "EconomizerQuestion",
    "economizer_question",
    "cabin_climate_command",
    "supply_air_temperature",
    "h_exterior_watts_per_square_meter_kelvin",
    "occupant_terms",
    "supply_temperature_for_heat",
    "cabin_step",
    "cabin_air_heat_demand",
]

#: Stefan-Boltzmann constant (CODATA 2018), W/(m2 K4).
STEFAN_BOLTZMANN_WATTS_PER_SQUARE_METER_KELVIN4 = 5.670374419e-8


@dataclasses.dataclass(frozen=True)
class CabinParameters(ParameterSet):
    """Parameters of the three-node cabin model (Eqs. 1-11).

    Geometry refers to a Tesla Model 3 (published exterior dimensions
    4694 mm x 1849 mm x 1443 mm, EPA passenger volume 97 ft3).  Areas that
    receive sunlight (``area_shell_sunlit_square_meters``,
    ``area_window_sunlit_square_meters``) are plan-view (horizontally
    projected) areas, to be used with the irradiance on a horizontal plane.
    See ``data/thermal_parameters.md`` for the derivation of each value.
    """

    # --- cabin shell, Eqs. (1)-(5) ---
    mass_shell_kilograms: float = param(
        180.0, plausible=(120, 260), unit="kg", bounds=(20.0, 1000.0),
        source="engineering estimate: ~60 kg glazing (about 5 m2 x 5 mm x 2500 kg/m3) + ~120 kg "
               "of body panels enclosing the cabin (Model 3 body-in-white ~300 kg)"
               "; plausible range: 4-6 mm glazing and 80-170 kg of panels; the range also covers the uncertainty of "
               "the heat capacity (specific heat held at its handbook mix)")
    specific_heat_shell_joules_per_kilogram_kelvin: float = param(
        620.0, unit="J/(kg K)", bounds=(300.0, 2000.0),
        source="mass-weighted mix of glass 840 and steel/aluminium 480-900 J/(kg K) (Incropera et al. 2007, Table A.1/A.3)")
    absorptivity_shell: float = param(
        0.5, unit="-", bounds=(0.0, 1.0),
        source="Zhao et al. 2025, Eq. (2): grey vehicle, alpha_sh = 0.5")
    area_shell_sunlit_square_meters: float = param(
        1.8, plausible=(1.2, 2.6), unit="m2", bounds=(0.0, 20.0),
        source="engineering estimate: opaque part (roof rails, pillars, door tops) of the cabin plan area "
               "~2.9 m x 1.75 m = 5.0 m2 of the Model 3, glazing excluded (Eq. 2)"
               "; plausible range: opaque share of the 5.0 m2 plan area depends on the glass-roof extent, +-0.6 m2")
    area_shell_outer_square_meters: float = param(
        16.0, plausible=(13.0, 19.0), unit="m2", bounds=(1.0, 60.0),
        source="engineering estimate: cabin envelope of a 2.6 m x 1.6 m x 1.1 m box incl. glazing (Eq. 3)"
               "; plausible range: box dimensions of the cabin +-10 %")
    area_shell_inner_square_meters: float = param(
        15.0, plausible=(12.0, 17.5), unit="m2", bounds=(1.0, 60.0),
        source="engineering estimate: outer area less shell/trim thickness (Eq. 5)"
               "; plausible range: outer area less 0.5-1 m2 for shell and trim thickness")
    h_air_shell_watts_per_square_meter_kelvin: float = param(
        5.0, plausible=(2.5, 8.0), unit="W/(m2 K)", bounds=(0.5, 50.0),
        source="free convection, constant (Zhao et al. 2025, Eq. 5); Churchill-Chu/horizontal-plate "
               "correlations give 2.5-4 for dT~10 K on 1 m surfaces (Incropera et al. 2007, ch. 9), "
               "5 allows for weak recirculation"
               "; plausible range: 2.5-4 by free-convection correlations, up to 8 with blower-driven recirculation")
    # --- interior mass, Eqs. (7)-(9) ---
    mass_interior_kilograms: float = param(
        60.0, plausible=(35.0, 100.0), unit="kg", bounds=(5.0, 500.0),
        source="engineering estimate: thermally active part of seats, dashboard, trim and carpet"
               "; plausible range: thermally active part of ~150 kg of seats, dashboard and trim, 25-65 %")
    specific_heat_interior_joules_per_kilogram_kelvin: float = param(
        1300.0, unit="J/(kg K)", bounds=(300.0, 3000.0),
        source="polymers, PU foam, leather 1200-1500 J/(kg K) (Incropera et al. 2007, Table A.3)")
    absorptivity_interior: float = param(
        0.8, plausible=(0.6, 0.9), unit="-", bounds=(0.0, 1.0),
        source="dark interior trim/upholstery, solar absorptance 0.8-0.9 (engineering estimate)"
               "; plausible range: grey to black trim and upholstery")
    transmittance_window: float = param(
        0.5, unit="-", bounds=(0.0, 1.0),
        source="Zhao et al. 2025 summer reference tau_w = 0.5 (the paper's cited glazing study gives 0.45)")
    area_window_sunlit_square_meters: float = param(
        3.2, plausible=(2.6, 3.8), unit="m2", bounds=(0.0, 20.0),
        source="engineering estimate: plan-view area of Model 3 windshield, glass roof and rear glass "
               "(cabin plan area 5.0 m2 minus 1.8 m2 opaque), Eq. (8)"
               "; plausible range: plan-view glazing +-0.6 m2 (complement of the opaque share)")
    area_interior_square_meters: float = param(
        8.0, plausible=(5.0, 12.0), unit="m2", bounds=(0.5, 40.0),
        source="engineering estimate: exposed surface of 5 seats, dashboard, door trims, carpet (Eqs. 4, 9)"
               "; plausible range: which seat, dash and trim surfaces exchange heat with the air")
    view_factor_interior_shell: float = param(
        0.9, plausible=(0.7, 1.0), unit="-", bounds=(0.0, 1.0),
        source="interior enclosed by the shell (F ~ 1) times grey-body emissivity ~0.9 (engineering estimate), Eq. (4)"
               "; plausible range: grey-body emissivity 0.8-0.95 and partial enclosure")
    h_air_interior_watts_per_square_meter_kelvin: float = param(
        5.0, plausible=(2.5, 8.0), unit="W/(m2 K)", bounds=(0.5, 50.0),
        source="free convection, same basis as h_air_shell (Incropera et al. 2007, ch. 9), Eq. (9)"
               "; plausible range: same basis as h_air_shell")
    # --- cabin air, Eqs. (10)-(11) ---
    volume_cabin_air_cubic_meters: float = param(
        2.75, unit="m3", bounds=(0.5, 20.0),
        source="Tesla Model 3 EPA passenger volume 97 ft3 = 2.75 m3 (fueleconomy.gov)")
    pwr_driver_watts: float = param(
        150.0, unit="W", bounds=(0.0, 500.0), source="Zhao et al. 2025 (driver 150 W)")
    pwr_passenger_watts: float = param(
        100.0, unit="W", bounds=(0.0, 500.0), source="Zhao et al. 2025 (passenger 100 W)")
    pwr_electronics_watts: float = param(
        150.0, unit="W", bounds=(0.0, 2000.0), source="Zhao et al. 2025 (electronic devices 150 W)")
    flow_fresh_air_per_person_cubic_meters_per_second: float = param(
        3.6e-3, unit="m3/s", bounds=(0.0, 0.05), source="Zhao et al. 2025 (3.6 L/s per person)")

    def constants(self, fluids: FluidParameters | None = None) -> "CabinConstants":
        """Derived constants for :func:`cabin_step`, computed once.

        Parameters
        ----------
        fluids : FluidParameters, optional
            Air properties (default :class:`evtms.components.fluids.FluidParameters`).

        Returns
        -------
        CabinConstants
            Named record of floats (capacitances, conductances, solar factors), read by field name.
        """
        fluids = fluids or FluidParameters()
        cp_air = fluids.specific_heat_air_joules_per_kilogram_kelvin
        rho_air = fluids.density_air_kilograms_per_cubic_meter
        return CabinConstants(
            capacitance_shell_joules_per_kelvin=self.mass_shell_kilograms
            * self.specific_heat_shell_joules_per_kilogram_kelvin,
            capacitance_interior_joules_per_kelvin=self.mass_interior_kilograms
            * self.specific_heat_interior_joules_per_kilogram_kelvin,
            capacitance_air_joules_per_kelvin=rho_air * self.volume_cabin_air_cubic_meters * cp_air,
            solar_shell_square_meters=self.absorptivity_shell * self.area_shell_sunlit_square_meters,
            solar_interior_square_meters=self.absorptivity_interior * self.transmittance_window
            * self.area_window_sunlit_square_meters,
            area_shell_outer_square_meters=self.area_shell_outer_square_meters,
            conductance_air_shell_watts_per_kelvin=self.h_air_shell_watts_per_square_meter_kelvin
            * self.area_shell_inner_square_meters,
            conductance_air_interior_watts_per_kelvin=self.h_air_interior_watts_per_square_meter_kelvin
            * self.area_interior_square_meters,
            radiation_interior_shell_watts_per_kelvin4=STEFAN_BOLTZMANN_WATTS_PER_SQUARE_METER_KELVIN4
            * self.area_interior_square_meters * self.view_factor_interior_shell,
            specific_heat_air_joules_per_kilogram_kelvin=cp_air,
            conductance_vent_per_person_watts_per_kelvin=rho_air
            * self.flow_fresh_air_per_person_cubic_meters_per_second * cp_air,
            pwr_driver_watts=self.pwr_driver_watts,
            pwr_passenger_watts=self.pwr_passenger_watts,
            pwr_electronics_watts=self.pwr_electronics_watts,
        )


class CabinConstants(NamedTuple):
    """Derived cabin constants (SI), read by field name by the step functions."""

    capacitance_shell_joules_per_kelvin: float  # m_sh c_sh (Eq. 1)
    capacitance_interior_joules_per_kelvin: float  # m_m c_m (Eq. 7)
    capacitance_air_joules_per_kelvin: float  # rho V c_air (Eq. 10)
    solar_shell_square_meters: float  # alpha_sh A_rad,sh (Eq. 2)
    solar_interior_square_meters: float  # alpha_m tau_w A_w (Eq. 8)
    area_shell_outer_square_meters: float  # A_sh,out (Eq. 3)
    conductance_air_shell_watts_per_kelvin: float  # h_a-sh A_sh,in (Eq. 5)
    conductance_air_interior_watts_per_kelvin: float  # h_a-m A_a-m (Eq. 9)
    radiation_interior_shell_watts_per_kelvin4: float  # sigma A_m F_m-sh (Eq. 4)
    specific_heat_air_joules_per_kilogram_kelvin: float
    conductance_vent_per_person_watts_per_kelvin: float  # rho V_dot c per person (Eq. 11)
    pwr_driver_watts: float
    pwr_passenger_watts: float
    pwr_electronics_watts: float


class CabinStep(NamedTuple):
    """Result of :func:`cabin_step`: new node temperatures (K) and the heat flows of the step (W).

    Heat flows are positive when they heat the node that receives them;
    the air-node flows (``load_*``, the cabin-air load terms of Eq. 11 and
    the supply term of Eq. 10) are evaluated at the new air temperature
    (backward Euler).
    """

    temp_shell_kelvin: float
    temp_interior_kelvin: float
    temp_cabin_kelvin: float
    load_shell_watts: float  # Eq. (5), into the air
    load_interior_mass_watts: float  # Eq. (9), into the air
    load_occupants_watts: float  # Q_occ of Eq. (11)
    load_ventilation_watts: float  # Q_vent of Eq. (11)
    load_electronics_watts: float  # Q_elec of Eq. (11)
    load_supply_air_watts: float  # m_sup c (T_sup - T_cab), Eq. (10)
    q_shell_solar_watts: float  # Eq. (2)
    q_shell_exterior_watts: float  # Eq. (3)
    q_shell_radiation_watts: float  # Eq. (4)
    q_shell_convection_watts: float  # -Eq. (5)
    q_interior_solar_watts: float  # Eq. (8)
    q_interior_convection_watts: float  # -Eq. (9)
    q_interior_radiation_watts: float  # -Eq. (4)


#: Names of the entries returned by :func:`cabin_step`, in order.
CABIN_STEP_FIELDS = CabinStep._fields


@njit
def h_exterior_watts_per_square_meter_kelvin(speed_meters_per_second: float) -> float:
    """Exterior convective coefficient of the shell, Eq. (6).

    Parameters
    ----------
    speed_meters_per_second : float
        Vehicle speed (negative values are treated as their magnitude).

    Returns
    -------
    float
        ``1.163 (4 + 12 sqrt(v))`` in W/(m2 K).
    """
    return 1.163 * (4.0 + 12.0 * math.sqrt(abs(speed_meters_per_second)))


@njit
def occupant_terms(occupants, const):
    """Metabolic heat and fresh-air conductance of the occupants (Eq. 11 terms).

    Returns
    -------
    tuple of float
        ``(q_occupants_watts, conductance_ventilation_watts_per_kelvin)``:
        driver 150 W plus 100 W per passenger; fresh air 3.6 L/s per person.
    """
    if occupants <= 0:
        return 0.0, 0.0
    return (const.pwr_driver_watts + (occupants - 1) * const.pwr_passenger_watts,
            const.conductance_vent_per_person_watts_per_kelvin * occupants)


@njit
def _air_node_kelvin(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, occupants, q_source_watts,
                     conductance_source_watts_per_kelvin, dt_s, const):
    """Cabin-air temperature after one backward-Euler step of Eqs. (10)-(11).

    ``C/dt (T_new - T) = G_sh (T_sh - T_new) + G_m (T_m - T_new) + Q_occ + Q_elec + G_vent (T_amb - T_new)
    + q_source - G_source T_new``, linear in ``T_new``: the supply air enters either as a stream
    (``q_source = G_sup T_sup``, ``G_source = G_sup``, :func:`cabin_step`) or as a fixed heat
    (``q_source = Q_sup``, ``G_source = 0``, :func:`supply_temperature_for_heat`).
    """
    q_occ, g_vent = occupant_terms(occupants, const)
    g_ash = const.conductance_air_shell_watts_per_kelvin
    g_am = const.conductance_air_interior_watts_per_kelvin
    k = const.capacitance_air_joules_per_kelvin / dt_s
    return ((k * temp_cabin_k + g_ash * temp_shell_k + g_am * temp_interior_k + q_occ + const.pwr_electronics_watts
             + g_vent * temp_amb_k + q_source_watts)
            / (k + g_ash + g_am + g_vent + conductance_source_watts_per_kelvin))


@njit
def cabin_step(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, speed_mps,
               solar_direct_w_m2, solar_diffuse_w_m2, occupants, mass_flow_supply_kgps,
               temp_supply_k, dt_s, const):
    """Advance the three cabin nodes by one time step, Eqs. (1)-(11).

    Parameters
    ----------
    temp_shell_k, temp_interior_k, temp_cabin_k : float
        Shell, interior-mass and cabin-air temperatures at the start of the
        step, K.
    temp_amb_k : float
        Ambient air temperature, K (also the fresh-air temperature).
    speed_mps : float
        Vehicle speed, m/s (Eq. 6).
    solar_direct_w_m2, solar_diffuse_w_m2 : float
        Direct and diffuse irradiance I_dir, I_diff, W/m2 (Eqs. 2 and 8).
    occupants : int
        Number of people including the driver (driver 150 W, each further
        passenger 100 W; fresh air 3.6 L/s per person).
    mass_flow_supply_kgps : float
        HVAC supply-air mass flow, kg/s (Eq. 10); 0 when the HVAC is off.
        The supply air is assumed to be recirculated (return air = cabin
        air), so only the fresh-air share per occupant enters at ambient.
    temp_supply_k : float
        Supply-air temperature, K.
    dt_s : float
        Time step, s.
    const : CabinConstants
        From :meth:`CabinParameters.constants`.

    Returns
    -------
    CabinStep
        16 entries named in :data:`CABIN_STEP_FIELDS`: the new shell,
        interior and air temperatures (K); the heat flows into the air from
        shell, interior mass, occupants, ventilation, electronics and supply
        air; into the shell: solar, exterior convection, radiation from the
        interior mass, convection from the air; into the interior mass:
        solar, convection from the air, radiation from the shell (W, positive
        when heating the receiving node).  The air-node flows are evaluated at
        the new air temperature (backward Euler).
    """
    g_ash = const.conductance_air_shell_watts_per_kelvin
    g_am = const.conductance_air_interior_watts_per_kelvin
    p_el = const.pwr_electronics_watts

    # --- cabin air, Eqs. (10)-(11), backward Euler (linear in T_cab) ---
    q_occ, g_vent = occupant_terms(occupants, const)
    g_sup = mass_flow_supply_kgps * const.specific_heat_air_joules_per_kilogram_kelvin
    t_cab = _air_node_kelvin(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, occupants,
                             g_sup * temp_supply_k, g_sup, dt_s, const)
    q_a_sh = g_ash * (temp_shell_k - t_cab)
    q_a_m = g_am * (temp_interior_k - t_cab)
    q_vent = g_vent * (temp_amb_k - t_cab)
    q_sup = g_sup * (temp_supply_k - t_cab)

    # --- shell, Eqs. (1)-(6), forward Euler ---
    irr = solar_direct_w_m2 + solar_diffuse_w_m2
    q_sol_sh = const.solar_shell_square_meters * irr
    h_e = h_exterior_watts_per_square_meter_kelvin(speed_mps)
    q_e_sh = h_e * const.area_shell_outer_square_meters * (temp_amb_k - temp_shell_k)
    ts2 = temp_shell_k * temp_shell_k
    tm2 = temp_interior_k * temp_interior_k
    q_m_sh = const.radiation_interior_shell_watts_per_kelvin4 * (tm2 * tm2 - ts2 * ts2)
    q_sh_conv = -q_a_sh
    t_sh = temp_shell_k + (q_sol_sh + q_e_sh + q_m_sh + q_sh_conv) * dt_s / const.capacitance_shell_joules_per_kelvin

    # --- interior mass, Eqs. (7)-(9), forward Euler ---
    q_sol_m = const.solar_interior_square_meters * irr
    q_m_conv = -q_a_m
    q_m_rad = -q_m_sh
    t_m = temp_interior_k + (q_sol_m + q_m_conv + q_m_rad) * dt_s / const.capacitance_interior_joules_per_kelvin

    return CabinStep(
        temp_shell_kelvin=t_sh, temp_interior_kelvin=t_m, temp_cabin_kelvin=t_cab,
        load_shell_watts=q_a_sh, load_interior_mass_watts=q_a_m, load_occupants_watts=q_occ,
        load_ventilation_watts=q_vent, load_electronics_watts=p_el, load_supply_air_watts=q_sup,
        q_shell_solar_watts=q_sol_sh, q_shell_exterior_watts=q_e_sh, q_shell_radiation_watts=q_m_sh,
        q_shell_convection_watts=q_sh_conv, q_interior_solar_watts=q_sol_m, q_interior_convection_watts=q_m_conv,
        q_interior_radiation_watts=q_m_rad)


@njit
def cabin_air_heat_demand(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k,
                          occupants, temp_setpoint_k, dt_s, const):
    """Supply-air heat that brings the cabin air to the set point in one step.

    Solves Eq. (10) (backward Euler, as in :func:`cabin_step`) for the supply
    term ``Q_sup = m_sup c_air (T_sup - T_cab)`` such that the air
    temperature after the step equals ``temp_setpoint_k``, with the other
    air-node flows evaluated at the set point.

    Parameters
    ----------
    temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k : float
        Node and ambient temperatures at the start of the step, K.
    occupants : int
        Number of people including the driver.
    temp_setpoint_k : float
        Desired cabin air temperature after the step, K.
    dt_s : float
        Time step, s.  ``math.inf`` gives the quasi-steady load (no air
        capacitance term).
    const : CabinConstants
        From :meth:`CabinParameters.constants`.

    Returns
    -------
    float
        Required supply heat, W: positive = heating demand, negative =
        cooling demand.  Feeding ``mass_flow_supply_kgps = Q / (c_air
        (T_sup - T_set))`` with the same ``T_sup`` into :func:`cabin_step`
        reproduces ``T_cab = T_set`` (for ``Q / (T_sup - T_set) >= 0``).
    """
    q_occ, g_vent = occupant_terms(occupants, const)
    t = temp_setpoint_k
    q_other = (const.conductance_air_shell_watts_per_kelvin * (temp_shell_k - t)
               + const.conductance_air_interior_watts_per_kelvin * (temp_interior_k - t) + q_occ
               + const.pwr_electronics_watts + g_vent * (temp_amb_k - t))
    storage = 0.0 if math.isinf(dt_s) else const.capacitance_air_joules_per_kelvin * (t - temp_cabin_k) / dt_s
    return storage - q_other


@njit
def supply_temperature_for_heat(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, occupants,
                                q_supply_watts, mass_flow_supply_kgps, dt_s, const):
    """Supply-air temperature with which :func:`cabin_step` delivers exactly ``q_supply_watts``.

    The air node is backward Euler, so the supply term ``m c (T_sup − T_cab,new)``
    depends on the new air temperature. Treating ``Q_sup`` as a fixed source,
    ``T_cab,new = (C/dt T_cab + Σ G T + Q_occ + Q_elec + Q_sup) / (C/dt + Σ G)``
    and ``T_sup = T_cab,new + Q_sup / (m c)`` (Eq. 10).  Used to apply the heat a
    heat pump actually delivered.

    Parameters
    ----------
    temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k : float
        Temperatures at the start of the step, K.
    occupants : int
        Number of people including the driver.
    q_supply_watts : float
        Heat the supply air must carry into the cabin, W (negative = cooling).
    mass_flow_supply_kgps : float
        Supply-air mass flow, kg/s (> 0).
    dt_s : float
        Time step, s.
    const : CabinConstants

    Returns
    -------
    float
        Supply-air temperature, K.
    """
    t_cab = _air_node_kelvin(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, occupants, q_supply_watts,
                             0.0, dt_s, const)
    return t_cab + q_supply_watts / (mass_flow_supply_kgps * const.specific_heat_air_joules_per_kilogram_kelvin)


class ClimateState(NamedTuple):
    """The cabin climate controller's memory between steps (:func:`cabin_climate_command`)."""

    mode: int  # evtms.components.control.MODE_*
    direction: int  # +1 heat demand, -1 cooling demand, 0 none (the demand hysteresis)
    mode_last_conditioning: int  # last heat-pump mode of the run (MODE_HEATING, MODE_COOLING; MODE_IDLE if none)
    time_in_mode_seconds: float  # time the mode has lasted before this step
    time_since_conditioning_seconds: float  # time since the last heating or cooling ended (0 while conditioning)


@njit
def climate_state_initial():
    """The controller at the start of a run: idle, no demand, every timer expired."""
    return ClimateState(MODE_IDLE, 0, MODE_IDLE, math.inf, math.inf)


class ClimateCommand(NamedTuple):
    """Result of :func:`cabin_climate_command`."""

    mode: int  # evtms.components.control.MODE_*
    direction: int  # +1 heat demand, -1 cooling demand, 0 none (the hysteresis state)
    mass_flow_supply_kgps: float
    temp_supply_k: float  # target supply temperature (outside air in ventilation)
    q_request_watts: float  # heat the supply air should carry: > 0 heating, < 0 cooling
    supply_limited: bool  # blower at its maximum flow and the supply temperature at its limit
    held: bool  # kept by its timers, the mode does not serve the demand (idle, or acting against its sign)
    state: ClimateState  # the controller's memory for the next step
    q_supply_max_watts: float = 0.0  # blend door: most heat the exchanger mass may hand to the supply air (>= 0)


class EconomizerQuestion(NamedTuple):
    """Result of :func:`economizer_question`: whether the economizer decision is open, and on which duty."""

    open: bool  # outside air and the heat pump could both meet the demand, and the mode may change now
    q_heat_pump_watts: float  # the heat pump's duty (> 0 heating, < 0 cooling)
    mass_flow_supply_heat_pump_kgps: float  # its blower flow
    mass_flow_supply_ventilation_kgps: float  # the blower flow with outside air for the same duty


@njit
def _demand_direction(direction_prev, demand_watts, q_on):
    """Direction of the demand with hysteresis: a demand starts above ``q_on`` and lasts until it changes sign."""
    if direction_prev != 0 and demand_watts * direction_prev > 0.0:
        return direction_prev
    if demand_watts > q_on:
        return 1
    if demand_watts < -q_on:
        return -1
    return 0


@njit
def _heat_pump_supply(direction, q_watts, temp_cabin_k, ctl, cp):
    """Supply of a heat-pump mode: (flow kg/s, |heat| W, supply K, limited) at the supply-temperature limit.

    The flow carries ``q_watts`` at the supply limit, between the blower's minimum and maximum; at the minimum the
    supply temperature approaches the cabin, at the maximum the heat is capped (``limited``).  A zero flow means
    the limit is on the wrong side of the cabin (the heat pump cannot act in this direction).
    """
    t_lim = ctl.temp_supply_heating_kelvin if direction > 0 else ctl.temp_supply_cooling_kelvin
    d_sup = direction * (t_lim - temp_cabin_k)
    if d_sup <= 0.0:
        return 0.0, 0.0, temp_cabin_k, True
    m = q_watts / (cp * d_sup)
    limited = False
    m_max = ctl.mass_flow_supply_max_kilograms_per_second
    if m > m_max:
        m = m_max
        q_watts = m * cp * d_sup
        limited = True
    m_min = ctl.mass_flow_supply_min_kilograms_per_second
    if m < m_min:
        m = m_min
    return m, q_watts, temp_cabin_k + direction * q_watts / (m * cp), limited


class _Options(NamedTuple):
    direction: int
    ventilation_ok: bool  # outside air acts in the demand's direction beyond its margin, within the blower's flow
    mass_flow_ventilation_kgps: float
    ventilation_helps: bool  # outside air acts in the demand's direction beyond its margin (maybe not all of it)
    heat_pump_ok: bool  # the heat-pump mode of the demand's direction may run (dead band, supply limit)
    may_leave: bool  # the current mode has lasted its dwell (and a conditioning mode its minimum on time, and has
    # spent its banked exchanger heat unless the cabin is a dead band past the set point against it)
    may_start: bool  # the compressor has been off for its minimum off time (or runs)


@njit(inline="always")  # into both callers: its arguments are not copied twice a step
def _options(state, demand_watts, temp_cabin_k, temp_amb_k, ctl, const, temp_exchanger_excess_k):
    cp = const.specific_heat_air_joules_per_kilogram_kelvin
    direction = _demand_direction(state.direction, demand_watts, ctl.pwr_cabin_mode_on_watts)
    mode = state.mode
    conditioning = mode == MODE_HEATING or mode == MODE_COOLING
    t_hold = ctl.time_mode_dwell_seconds
    if conditioning and ctl.time_conditioning_on_min_seconds > t_hold:
        t_hold = ctl.time_conditioning_on_min_seconds
    may_leave = state.time_in_mode_seconds >= t_hold
    if conditioning and may_leave:
        # coasting: a heating (cooling) mode whose demand ended keeps the heat (cold) banked in the exchanger mass
        # for the cabin's next demand in its direction; it gives way only once that bank is spent or the cabin is a
        # dead band past the set point against it (a genuine change of need)
        mdir = 1 if mode == MODE_HEATING else -1
        banked = mdir * temp_exchanger_excess_k > ctl.temp_exchanger_spent_kelvin
        past = mdir * (temp_cabin_k - ctl.temp_cabin_setpoint_kelvin) >= ctl.temp_cabin_dead_band_kelvin
        if banked and not past and _demand_direction(state.direction, demand_watts,
                                                      ctl.pwr_cabin_mode_on_watts) != mdir:
            may_leave = False
    may_start = conditioning or state.time_since_conditioning_seconds >= ctl.time_conditioning_off_min_seconds
    vent_ok = False
    vent_helps = False
    m_vent = 0.0
    hp_ok = False
    if direction != 0:
        q = abs(demand_watts)
        d_out = direction * (temp_amb_k - temp_cabin_k)  # > 0: outside air acts in the wanted direction
        margin = ctl.temp_economizer_margin_kelvin
        if mode == MODE_VENTILATION and state.direction == direction:
            margin -= ctl.temp_economizer_hysteresis_kelvin
        if d_out > 0.0 and d_out >= margin:
            vent_helps = True
            m_vent = q / (cp * d_out)
            vent_ok = m_vent <= ctl.mass_flow_supply_max_kilograms_per_second
        target = MODE_HEATING if direction > 0 else MODE_COOLING
        t_lim = ctl.temp_supply_heating_kelvin if direction > 0 else ctl.temp_supply_cooling_kelvin
        # the dead band guards a change of direction, not a return to the last mode or a handover from outside
        # air already acting this way
        hp_ok = direction * (t_lim - temp_cabin_k) > 0.0 and (
            mode == target or state.mode_last_conditioning == target
            or (mode == MODE_VENTILATION and state.direction == direction)
            or direction * (ctl.temp_cabin_setpoint_kelvin - temp_cabin_k) >= ctl.temp_cabin_dead_band_kelvin)
    return _Options(direction, vent_ok, m_vent, vent_helps, hp_ok, may_leave, may_start)


@njit
def economizer_question(state, demand_watts, temp_cabin_k, temp_amb_k, ctl, const, temp_exchanger_excess_k=0.0):
    """Whether this step's mode choice needs the heat pump's power, and for which duty.

    The economizer (ventilation with outside air) is chosen by comparing the blower power it needs with the
    power the heat pump would draw for the same demand (compressor and fans,
    :func:`evtms.components.heat_pump.conditioning_power_estimate`).  That comparison is *open* only when both
    could meet the demand and the controller may switch between them now (dwell, minimum on and off times);
    otherwise :func:`cabin_climate_command` needs no price.

    Parameters
    ----------
    state : ClimateState
    demand_watts, temp_cabin_k, temp_amb_k, ctl, const, temp_exchanger_excess_k
        As in :func:`cabin_climate_command`.

    Returns
    -------
    EconomizerQuestion
    """
    o = _options(state, demand_watts, temp_cabin_k, temp_amb_k, ctl, const, temp_exchanger_excess_k)
    if not (o.ventilation_ok and o.heat_pump_ok):
        return EconomizerQuestion(False, 0.0, 0.0, 0.0)
    target = MODE_HEATING if o.direction > 0 else MODE_COOLING
    mode = state.mode
    if mode == MODE_VENTILATION or mode == target:
        open_ = o.may_leave and (mode == target or o.may_start)
    else:
        open_ = o.may_leave and o.may_start
    if not open_:
        return EconomizerQuestion(False, 0.0, 0.0, 0.0)
    m, q, _, _ = _heat_pump_supply(o.direction, abs(demand_watts), temp_cabin_k, ctl,
                                   const.specific_heat_air_joules_per_kilogram_kelvin)
    return EconomizerQuestion(True, o.direction * q, m, o.mass_flow_ventilation_kgps)


@njit(reference_counts=False, inline="always")
def cabin_climate_command(state, demand_watts, temp_cabin_k, temp_amb_k, pwr_heat_pump_watts, pwr_ventilation_watts,
                          dt_s, ctl, const, temp_exchanger_excess_k=0.0):
    """Cabin climate mode, supply-air flow and temperature from the heat demand (Eq. 10).

    Parameters
    ----------
    state : ClimateState
        The controller's memory (:func:`climate_state_initial` at the start, then ``command.state``).
    demand_watts : float
        Heat to add to the cabin air (PI output; negative = to remove).
    temp_cabin_k, temp_amb_k : float
        Cabin air and ambient temperatures, K.
    pwr_heat_pump_watts, pwr_ventilation_watts : float
        Electrical power of the heat pump and of ventilation for this demand
        (:func:`evtms.components.heat_pump.conditioning_power_estimate`) when
        :func:`economizer_question` says the decision is open; NaN otherwise.
    dt_s : float
        Time step, s (advances the timers).
    ctl : evtms.components.control.ControlConstants
    const : CabinConstants
    temp_exchanger_excess_k : float
        Cabin-side exchanger mass minus cabin air, K (``E / C``; > 0 heat banked
        in it, < 0 cold); 0 for none.

    Returns
    -------
    ClimateCommand

    Notes
    -----
    *Demand.* A heating (cooling) demand starts once it exceeds
    ``pwr_cabin_mode_on_watts`` and lasts until the demand changes sign;
    without demand the HVAC idles (recirculation off, only the occupants'
    fresh air, which the cabin model always carries).  The heat pump starts a
    heating or cooling mode other than its last one only once the cabin is
    ``temp_cabin_dead_band_kelvin`` away from its set point in that direction
    (not when it takes over from outside air already acting that way).

    *Economizer.* Outside air can meet the demand when the ambient is at least
    ``temp_economizer_margin_kelvin`` on the right side of the cabin (while
    ventilating, ``temp_economizer_hysteresis_kelvin`` less) and the blower
    can carry it.  When the heat pump could too, the cheaper of the two is
    chosen by electrical power, with ``economizer_power_hysteresis_fraction``:
    ventilation is entered below ``(1 - h)`` times the heat pump's power and
    left above ``(1 + h)`` times it.  Without a price (NaN) outside air is
    taken whenever it can meet the demand.

    *Timers* (:class:`evtms.components.control.ControlParameters`).  Every mode
    lasts at least ``time_mode_dwell_seconds``; heating and cooling at least
    ``time_conditioning_on_min_seconds``; after either ends, the compressor
    starts a cabin mode again only after ``time_conditioning_off_min_seconds``
    (until then outside air is used if it acts in the demand's direction beyond
    its margin, at up to the blower's full flow even if that cannot meet the
    whole demand, otherwise the HVAC idles).
    A heating or cooling mode held against a demand that changed sign keeps
    the mode with the blower off and asks the heat pump for
    nothing (``q_request_watts = 0``: the compressor stops, or stays off, and a
    heating mode's blend door closes, so the heat banked in the exchanger mass
    is kept for the next heat demand instead of pushing the light cabin air
    past its set point); ventilation carries outside air only while it acts in
    the demand's direction (``held``: the caller keeps the PI's integral from
    learning from such a step).  Hence at most
    ``3600 / time_mode_dwell_seconds`` mode changes and ``3600 /
    (time_conditioning_on_min_seconds + time_conditioning_off_min_seconds)``
    compressor starts for the cabin per hour.

    *Coasting.* A heating (cooling) mode that has lasted its dwell and minimum
    on time but whose demand ended is kept (held, compressor off) while the
    exchanger mass is more than ``temp_exchanger_spent_kelvin`` warmer (colder)
    than the cabin, i.e. while heat banked by on/off cycling at the
    compressor's minimum speed is still there for the next demand in its
    direction, unless the cabin is ``temp_cabin_dead_band_kelvin`` past the set
    point against the mode.  So heating gives way to cooling (or to outside
    air, which would otherwise meet a cabin still to be warmed by the bank)
    only on a genuine change of need, not on the overshoot of one cycle.

    *Supply.* The heat pump supplies the demand at the supply-temperature
    limit (12 °C cooling, 50 °C heating) with the flow that carries it,
    between the blower's minimum and maximum flow; at the minimum flow the
    supply temperature approaches the cabin instead, at the maximum the
    delivered heat is capped (``supply_limited``).

    *Blend door* (``q_supply_max_watts``).  The heat the cabin-side exchanger
    mass may hand to the supply air: in heating the heat asked for
    (``q_request_watts``, itself within the supply-temperature limit), so that
    heat the compressor delivers beyond the request at its minimum speed (on/off
    cycling) stays banked in the exchanger mass and reaches the cabin only as
    the demand asks for it, instead of overshooting the light cabin air; in
    every other mode 0 (the air bypasses the heater core: a hot core does not
    heat a cabin that is ventilated, cooled or idle; a cold core still cools
    the air that passes it).
    """
    cp = const.specific_heat_air_joules_per_kilogram_kelvin
    o = _options(state, demand_watts, temp_cabin_k, temp_amb_k, ctl, const, temp_exchanger_excess_k)
    direction = o.direction
    mode_prev = state.mode
    target = MODE_HEATING if direction > 0 else MODE_COOLING
    # the mode the demand asks for
    if direction == 0:
        wanted = MODE_IDLE
    elif o.ventilation_ok and o.heat_pump_ok and not (math.isnan(pwr_heat_pump_watts)
                                                       or math.isnan(pwr_ventilation_watts)):
        h = ctl.economizer_power_hysteresis_fraction
        ratio = 1.0 + h if mode_prev == MODE_VENTILATION else 1.0 - h
        wanted = MODE_VENTILATION if pwr_ventilation_watts <= ratio * pwr_heat_pump_watts else target
    elif o.ventilation_ok:
        wanted = MODE_VENTILATION
    elif o.heat_pump_ok:
        wanted = target
    else:
        wanted = MODE_IDLE
    # the timers
    mode = mode_prev
    if wanted != mode_prev and o.may_leave:
        mode = wanted
        starts = (wanted == MODE_HEATING or wanted == MODE_COOLING) and not (
            mode_prev == MODE_HEATING or mode_prev == MODE_COOLING)
        if starts and not o.may_start:
            # the compressor waits its minimum off time: outside air bridges it if it acts the right way at all
            # (at up to the blower's full flow), otherwise the HVAC idles
            mode = MODE_VENTILATION if o.ventilation_helps else MODE_IDLE
    held = mode != wanted and mode == MODE_IDLE
    # the supply of the chosen mode
    m = 0.0
    t_sup = temp_cabin_k
    q_req = 0.0
    limited = False
    if mode == MODE_VENTILATION:
        d = temp_amb_k - temp_cabin_k
        v = 1 if d > 0.0 else -1  # the direction outside air acts in
        q = v * demand_watts
        held = q <= 0.0
        if q > 0.0 and abs(d) > 0.0:
            m = q / (cp * abs(d))
            m_max = ctl.mass_flow_supply_max_kilograms_per_second
            if m > m_max:
                m = m_max
                limited = True
            t_sup = temp_amb_k
            q_req = m * cp * d
    elif mode == MODE_HEATING or mode == MODE_COOLING:
        mdir = 1 if mode == MODE_HEATING else -1
        q = mdir * demand_watts
        if q <= 0.0:
            held = True
        m, q, t_sup, limited = _heat_pump_supply(mdir, q if q > 0.0 else 0.0, temp_cabin_k, ctl, cp)
        if held:
            m, q, t_sup = 0.0, 0.0, temp_cabin_k  # held against the demand: blower off, nothing asked of the heat pump
        elif m == 0.0:
            # the supply-air limit is on the wrong side of the cabin: the heat pump cannot act this way
            mode = MODE_IDLE if o.may_leave else mode_prev
            held = True
            t_sup = temp_cabin_k
        if not held:
            q_req = mdir * q
    q_sup_max = q_req if (mode == MODE_HEATING and q_req > 0.0) else 0.0  # the blend door
    conditioning = mode == MODE_HEATING or mode == MODE_COOLING
    new_state = ClimateState(
        mode=mode, direction=direction,
        mode_last_conditioning=mode if conditioning else state.mode_last_conditioning,
        time_in_mode_seconds=state.time_in_mode_seconds + dt_s if mode == mode_prev else dt_s,
        time_since_conditioning_seconds=0.0 if conditioning else state.time_since_conditioning_seconds + dt_s)
    return ClimateCommand(mode, direction, m, t_sup, q_req, limited, held, new_state, q_sup_max)


@njit
def supply_air_temperature(mode, q_to_air_watts, mass_flow_supply_kgps, temp_shell_k, temp_interior_k, temp_cabin_k,
                           temp_amb_k, occupants, dt_s, const):
    """Supply-air temperature that carries the exchanger's heat into the cabin (Eq. 10).

    In ventilation the outside air passes the exchanger: ``T_amb + q / (m c)``;
    with the heat pump the temperature that delivers ``q`` to the cabin air
    node exactly (:func:`supply_temperature_for_heat`); without flow the
    cabin temperature (no supply heat).
    """
    if mass_flow_supply_kgps <= 0.0:
        return temp_cabin_k
    if mode == MODE_VENTILATION:
        return temp_amb_k + q_to_air_watts / (mass_flow_supply_kgps * const.specific_heat_air_joules_per_kilogram_kelvin)
    return supply_temperature_for_heat(temp_shell_k, temp_interior_k, temp_cabin_k, temp_amb_k, occupants,
                                       q_to_air_watts, mass_flow_supply_kgps, dt_s, const)
