"""Battery pack: equivalent circuit and lumped thermal model, Eqs. (12)-(16).

Tesla Model 3 Standard Range pack: 2976 cylindrical 2170 cells (21 mm x
70 mm), 96 bricks in series of 31 cells in parallel, 3.7 V nominal per cell.

* heat generation after Bernardi et al. (1985), Eqs. (13)-(14),
  ``Q = N (I^2 R - I T dU/dT)`` with the signed cell current of the
  equivalent circuit (below; the paper's ``I = P_bat / (N V_cell)`` with
  the nominal voltage), positive on discharge (``P_bat > 0``) and
  negative on charge and regeneration, and the resistance at the pack's
  temperature and state of charge.  The Joule term ``I^2 R`` always
  heats; the reversible (entropic) term ``-I T dU/dT`` changes sign with
  the current: with ``dU/dT < 0`` (NCA/NMC against graphite at mid state of
  charge) it heats on discharge and cools on charge.  The paper writes
  Eq. (13) in this form but takes ``P_bat`` as the absolute value of the
  power, which makes the reversible heat a heat source in both directions;
  that breaks its reversibility (a charge-discharge cycle at small current
  would then generate net heat of first order in ``I``, where
  thermodynamics allows only the second-order Joule heat), so here the
  current keeps its sign;
* convection from the pack bottom area to the underbody air, Eq. (15), with
  a coefficient that grows with the vehicle speed
  (:func:`conductance_air_watts_per_kelvin`): the paper's natural
  convection coefficient while parked, combined with forced convection of
  the underbody flow (turbulent flat plate over the pack length, through
  the pack enclosure) while driving.  The paper takes the coefficient
  constant because the chassis air flow is slow; at 50-130 km/h the
  underbody flow is not slow;
* a 50 % ethylene-glycol coolant loop touching 1/6 of every cell's side area
  (``A = N pi d h / 6``), Eq. (16).  For an isothermal pack the LMTD
  relation of Eq. (16) is exactly the epsilon-NTU form
  ``eps = 1 - exp(-hA / (m_dot c))``,
  ``Q_cool = eps m_dot c (T_in - T_bat)`` (heat into the pack).

The pack is also an **equivalent circuit** (:func:`battery_electrical`): every
cell is an open-circuit voltage ``U(SOC)`` (:data:`OCV_CELL_TABLE`, NCA/graphite)
behind a resistance ``R(T, SOC) = R_25 exp(E_a/R_g (1/T - 1/T_25)) f(SOC)``
(Arrhenius in the pack temperature, :data:`RESISTANCE_SOC_FACTOR_TABLE` for the
state of charge); the cell current follows from the terminal power,
``P = I (U - I R)``, and the battery's chemical power is ``I U = P + I^2 R``.
The same current and resistance heat the pack (Eqs. 13-14), so the loss
charged to the state of charge is exactly the Joule heat of the thermal
model.  A cold pack limits both directions: discharge by the cut-off voltage
(``U - I R >= V_min``) and charge, i.e. regeneration, by a current limit that
falls linearly to zero between ``temp_charge_full_celsius`` and
``temp_charge_zero_celsius`` (lithium plating); power the pack refuses is
reported (regeneration refused goes to the friction brakes).  Not modelled:
the charge-voltage limit near full charge (the drive starts at the top of
FASTSim's usable window, which is the usable, not the cell's, maximum), the
transient (RC) polarisation, and a usable energy that depends on
temperature (at the C-rates of driving, 0.1-1 C, the loss of capacity of a
cold cell is mostly the earlier cut-off of a higher resistance, which the
discharge limit above represents for power but not for energy).

The coolant loop has its own thermal mass (:func:`coolant_loop_step`): the
PTC heater and the chiller heat or cool the loop, and the pack exchanges
heat with the loop coolant (Eq. 16 with the loop temperature as inlet).  All step functions are compiled
(:mod:`evtms.core.jit`) and take plain floats; read the parameters once with
:meth:`BatteryParameters.constants`.

Control of the pack temperature also lives here: :func:`chiller_request`
(a PID sets the coolant flow through the chiller when the pack is warm,
Eq. 16) and :func:`ptc_heater_command` (the PTC in the coolant loop heats
the pack to a target with a restart hysteresis; the paper's policy preheats
to 20 °C, paper "Operating mode definition").

The electrical layout (cell count, series/parallel, nominal voltage, energy) is
:class:`PackParameters`, shared with the powertrain; :class:`BatteryParameters`
holds the thermal properties only.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from evtms.core.interpolation import interp_linear
from evtms.core.jit import njit
from evtms.components.control import hysteresis, pid_update
from evtms.components.fluids import FluidParameters, effectiveness
from evtms.core.parameters import ParameterError, ParameterSet, param

__all__ = [
    "PackParameters",
    "PACK_COOLING",
    "CELL_FORMATS",
    "BatteryParameters",
    "BatteryConstants",
    "BatteryStep",
    "chiller_request",
    "ptc_heater_command",
    "battery_heat_generation_watts",
    "BatteryElectrical",
    "battery_electrical",
    "cell_open_circuit_volts",
    "cell_resistance_ohms",
    "OCV_CELL_TABLE",
    "RESISTANCE_SOC_FACTOR_TABLE",
    "conductance_air_watts_per_kelvin",
    "conductance_air_series",
    "battery_step",
    "battery_step_at_conductance",
    "coolant_loop_step",
    "CoolantCommand",
    "battery_coolant_command",
]


#: Open-circuit voltage of an NCA/graphite 2170 cell against state of charge, ``(SOC, volts)``.
#: Engineering estimate of the typical shape: 3.0 V empty to 4.18 V full, 3.6-3.7 V at mid state of charge
#: (open-circuit curves of NCA/graphite cylindrical cells, e.g. Panasonic NCR18650B and Tesla/Panasonic 2170
#: teardown measurements); the mean over the window, 3.66 V, matches the 3.7 V nominal of the paper within 1 %.
OCV_CELL_TABLE = ((0.0, 3.00), (0.05, 3.30), (0.10, 3.42), (0.20, 3.52), (0.30, 3.60), (0.40, 3.66),
                  (0.50, 3.73), (0.60, 3.81), (0.70, 3.90), (0.80, 3.99), (0.90, 4.08), (1.00, 4.18))
#: Factor on the mid-SOC cell resistance against state of charge, ``(SOC, factor)``.  Engineering estimate: the
#: DC resistance of NCA/NMC cells is flat between about 30 and 90 % and rises towards empty (by 1.5-2x at a few
#: per cent) as the cathode's lithiation kinetics slow (pulse-test resistance maps of 18650/21700 cells).
RESISTANCE_SOC_FACTOR_TABLE = ((0.0, 1.8), (0.05, 1.5), (0.10, 1.3), (0.20, 1.1), (0.30, 1.0), (0.90, 1.0),
                               (1.00, 1.05))


#: Pack thermal systems (:attr:`BatteryParameters.pack_cooling`).
PACK_COOLING = ("liquid", "passive-air")
#: Cell formats (:attr:`BatteryParameters.format_cell`).
CELL_FORMATS = ("cylindrical", "pouch")


@dataclasses.dataclass(frozen=True)
class PackParameters(ParameterSet):
    """Traction battery pack of the Tesla Model 3 Standard Range (paper, "Battery package")."""

    cells_total: int = param(2976, unit="-", source="paper: 2976 cells of type 2170", bounds=(1, 20000))
    cells_per_brick: int = param(31, unit="-", source="paper: 31 cells in parallel per brick", bounds=(1, 200))
    bricks_in_series: int = param(96, unit="-", source="paper: 2×25 + 2×23 bricks in series", bounds=(1, 400))
    voltage_cell_nominal_volts: float = param(3.7, unit="V", source="paper: nominal cell voltage", bounds=(2.0, 5.0))
    energy_capacity_joules: float = param(
        60e3 * 3600.0, unit="J", source="paper: 60 kWh Model 3 Standard Range", bounds=(1e6, 1e9)
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.cells_per_brick * self.bricks_in_series != self.cells_total:
            raise ParameterError(
                f"PackParameters: cells_per_brick × bricks_in_series = "
                f"{self.cells_per_brick * self.bricks_in_series} must equal cells_total = {self.cells_total}"
            )

    @property
    def voltage_pack_nominal_volts(self) -> float:
        """Nominal pack voltage, 96 × 3.7 V = 355.2 V."""
        return self.bricks_in_series * self.voltage_cell_nominal_volts

    @property
    def capacity_cell_amp_hours(self) -> float:
        """Cell capacity implied by the pack energy (≈ 5.45 Ah)."""
        return self.energy_capacity_joules / 3600.0 / (self.cells_total * self.voltage_cell_nominal_volts)


@dataclasses.dataclass(frozen=True)
class BatteryParameters(ParameterSet):
    """Parameters of the battery-pack thermal model (Eqs. 12-16)."""

    pack_cooling: str = param(
        "liquid", choices=PACK_COOLING, unit="-",
        source="Zhao et al. 2025: a 50 % glycol loop with PTC heater and chiller (Tesla Model 3); "
               "'passive-air': no coolant loop, no pack heater or chiller, the pack exchanges heat only with the "
               "air under it (Eq. 15) and with its own losses (e.g. Nissan Leaf 30 kWh)")
    format_cell: str = param(
        "cylindrical", choices=CELL_FORMATS, unit="-",
        source="Zhao et al. 2025: cylindrical 2170 cells; 'pouch': laminated cells whose two faces "
               "(height_cell_meters x width_cell_meters) are their side area")
    diameter_cell_meters: float = param(
        0.021, unit="m", bounds=(0.005, 0.1), source="2170 format, 21 mm (Zhao et al. 2025); cylindrical cells")
    height_cell_meters: float = param(
        0.070, unit="m", bounds=(0.01, 0.5),
        source="2170 format, 70 mm (Zhao et al. 2025); a pouch cell's long face side")
    width_cell_meters: float | None = param(
        None, optional=True, unit="m", bounds=(0.01, 0.5),
        source="pouch cells only: the face's other side (None for cylindrical cells)")
    mass_cell_kilograms: float = param(
        0.068, unit="kg", bounds=(0.01, 3.0),
        source="typical 2170 (21700) NCA/NMC cell mass 66-70 g (e.g. LG INR21700-M50 datasheet, max. 69.25 g)")
    specific_heat_cell_joules_per_kilogram_kelvin: float = param(
        830.0, unit="J/(kg K)", bounds=(500.0, 2000.0),
        source="NCA cylindrical cell, ~830 J/(kg K) at 30-40 C and 50% SoC "
               "(literature summary, batterydesign.net 'Specific heat capacity of lithium ion cells')")
    resistance_cell_ohms: float = param(
        0.025, plausible=(0.015, 0.04), unit="ohm", bounds=(1e-4, 1.0),
        source="engineering estimate: DC resistance of 2170/21700 NCA/NMC cells is typically "
               "20-30 mOhm at 25 C and mid SoC (manufacturer datasheets, pulse tests); pack 96s31p -> 77 mOhm; "
               "the value at 25 C and 30-90 % SoC of the equivalent circuit (battery_electrical), which scales it "
               "with temperature (activation_energy_resistance_joules_per_mole) and state of charge"
               "; plausible range: datasheet 20-30 mOhm at 25 C; lower for recent cells")
    activation_energy_resistance_joules_per_mole: float = param(
        25000.0, plausible=(18000.0, 35000.0), unit="J/mol", bounds=(0.0, 100000.0),
        source="engineering estimate: Arrhenius activation energy of the DC resistance of NCA/NMC-graphite cells, "
               "R(T) = R_25 exp(E_a/R_g (1/T - 1/T_25)); 25 kJ/mol gives 2.3x at 0 C, 6x at -20 C and 17x at -40 C, "
               "the growth cold-cell measurements show (e.g. 18650 cells at -20 C against 25 C, Ji, Zhang & Wang "
               "2013, J. Electrochem. Soc. 160:A636)"
               "; plausible range: electrolyte conduction (~15-20 kJ/mol) to charge transfer (~50 kJ/mol) dominating")
    voltage_cell_min_volts: float = param(
        2.5, unit="V", bounds=(2.0, 3.5),
        source="discharge cut-off voltage of 21700 NCA/NMC cells, 2.5 V (e.g. LG INR21700-M50 datasheet); "
               "the terminal voltage may not fall below it, which limits the discharge power of a cold pack")
    c_rate_charge_max_per_hour: float = param(
        1.5, plausible=(1.0, 3.0), unit="1/h", bounds=(0.1, 10.0),
        source="engineering estimate: charge current the pack accepts in regeneration when warm, as a C-rate "
               "(1.5 C = 90 kW for the 60 kWh pack, above the motor's regeneration at the cycles' decelerations)"
               "; plausible range: 1-3 C (fast-charge peaks of 2170 packs reach about 2.5-3 C)")
    temp_charge_zero_celsius: float = param(
        -10.0, plausible=(-20.0, 0.0), unit="C", bounds=(-40.0, 20.0),
        source="engineering estimate: pack temperature at and below which the pack accepts no charge current; "
               "21700 NCA/NMC datasheets rate standard charging from 0 C (e.g. LG INR21700-M50: charge 0-45 C) "
               "and battery management systems allow a reduced current below it, to about -10 C, to avoid "
               "lithium plating on the graphite"
               "; plausible range: -20 C (trickle charge allowed) to 0 C (the datasheet limit taken as zero)")
    temp_charge_full_celsius: float = param(
        20.0, plausible=(10.0, 25.0), unit="C", bounds=(-30.0, 45.0),
        source="engineering estimate: pack temperature from which the full charge current is accepted; between "
               "the zero and this temperature the limit rises linearly (plating risk falls as the anode kinetics "
               "speed up), e.g. 0.5 C at 0 C"
               "; plausible range: 10-25 C, the temperatures to which packs are preconditioned for fast charging")
    entropy_coefficient_volts_per_kelvin: float = param(
        -1.0e-4, plausible=(-0.0003, 0.0001), unit="V/K", bounds=(-2e-3, 2e-3),
        source="engineering estimate: dU_OC/dT of NCA or NMC against graphite is negative over most of the "
               "state-of-charge window, of order -0.1 mV/K at mid SoC and between about -0.4 and +0.1 mV/K "
               "over the window (entropy profiles of Panasonic NCR18650 NCA cells, Serik et al. 2024, Heliyon "
               "10:e37654; NCA, NMC and graphite electrodes, Viswanathan et al. 2010, J. Power Sources "
               "195:3720); sign convention: the open-circuit voltage falls as the cell warms, so with the "
               "discharge current positive the reversible heat -I T dU/dT heats on discharge and cools on charge "
               "(Eq. 13 with a signed current)"
               "; plausible range: sign and size vary with SoC over the drive")
    h_air_watts_per_square_meter_kelvin: float = param(
        5.0, plausible=(2.0, 10.0), unit="W/(m2 K)", bounds=(0.0, 50.0),
        source="natural convection under the floor, 2-10 W/(m2 K) for gases (Incropera et al. 2007); Eq. (15); "
               "the coefficient of the parked car, and the floor of the mixed natural/forced coefficient while "
               "driving (conductance_air_watts_per_kelvin)"
               "; plausible range: natural convection of gases 2-10 W/(m2 K)")
    area_bottom_square_meters: float = param(
        3.0, plausible=(2.5, 3.3), unit="m2", bounds=(0.0, 20.0),
        source="engineering estimate: Model 3 pack footprint ~2.1 m x 1.45 m (Eq. 15)"
               "; plausible range: pack footprint +-15 %")
    length_underbody_flow_meters: float = param(
        2.1, plausible=(1.9, 2.3), unit="m", bounds=(0.1, 10.0),
        source="engineering estimate: Model 3 pack length along the car, ~2.1 m of the ~2.1 m x 1.45 m footprint; "
               "flow length L of the underbody flat-plate correlation"
               "; plausible range: pack length +-10 %")
    ratio_underbody_air_speed: float = param(
        0.5, plausible=(0.3, 0.8), unit="-", bounds=(0.0, 1.5),
        source="engineering estimate: air speed relative to the car in the gap between the pack floor and the road, "
               "as a fraction of the driving speed; the floor and road boundary layers, the wheels and the "
               "suspension slow the underbody flow below the driving speed"
               "; plausible range: 0.3-0.8 of the driving speed, depending on ground clearance and underbody "
               "roughness")
    resistance_enclosure_square_meter_kelvin_per_watt: float = param(
        0.1, plausible=(0.05, 0.2), unit="m2 K/W", bounds=(0.0, 10.0),
        source="engineering estimate: area-specific thermal resistance between the cells and the outer face of the "
               "pack floor (polymer cell carrier, insulation sheet and air gaps of a few mm at 0.03-0.2 W/(m K), "
               "aluminium floor plate negligible); in series with the forced convection of the underbody flow, "
               "it caps the driving coefficient at 1/R = 10 W/(m2 K)"
               "; plausible range: 0.05-0.2 m2 K/W for a few mm of polymer and air between cells and floor")
    kinematic_viscosity_air_square_meters_per_second: float = param(
        15.89e-6, unit="m2/s", bounds=(5e-6, 5e-5),
        source="dry air at 300 K (Incropera et al. 2007, Table A.4); the forced-convection coefficient scales "
               "with nu^-0.8 k, about 10 % higher at 250 K")
    thermal_conductivity_air_watts_per_meter_kelvin: float = param(
        0.0263, unit="W/(m K)", bounds=(0.01, 0.05),
        source="dry air at 300 K (Incropera et al. 2007, Table A.4)")
    prandtl_air: float = param(
        0.707, unit="-", bounds=(0.5, 1.0), source="dry air at 300 K (Incropera et al. 2007, Table A.4)")
    h_coolant_watts_per_square_meter_kelvin: float = param(
        300.0, plausible=(150.0, 600.0), unit="W/(m2 K)", bounds=(1.0, 10000.0),
        source="engineering estimate: laminar 50% EG flow in the cooling ribbon (~1000 W/(m2 K)) "
               "in series with the thermal-interface layer, effective 300 W/(m2 K); Eq. (16)"
               "; plausible range: thermal-interface resistance uncertain by a factor of 2 either way")
    contact_fraction_side_area: float = param(
        1.0 / 6.0, unit="-", bounds=(0.0, 1.0), source="Zhao et al. 2025: 1/6 of each cell side area")
    capacitance_coolant_loop_joules_per_kelvin: float = param(
        17000.0, plausible=(10000.0, 30000.0), unit="J/K", bounds=(100.0, 200000.0),
        source="engineering estimate: ~4 L of 50 % glycol in the pack loop (4.3 kg x 3300 J/(kg K) = 14 kJ/K) plus "
               "~3 kg of aluminium in cooling ribbons, chiller and PTC core (2.7 kJ/K); the heat of the PTC and "
               "the chiller passes through this mass on its way to or from the pack"
               "; plausible range: 3-7 L of coolant and 2-5 kg of aluminium in the loop")

    def constants(self, pack: PackParameters | None = None, fluids: FluidParameters | None = None) -> "BatteryConstants":
        """Derived constants for the step functions, computed once.

        Parameters
        ----------
        pack : PackParameters, optional
            Electrical layout (cell count and nominal cell voltage, Eq. 14);
            default: the paper's Model 3 Standard Range.
        fluids : FluidParameters, optional
            Coolant properties (default :class:`evtms.components.fluids.FluidParameters`).
        """
        pack = pack or PackParameters()
        if (self.format_cell == "pouch") != (self.width_cell_meters is not None):
            raise ParameterError(
                f"BatteryParameters: width_cell_meters is {'required' if self.format_cell == 'pouch' else 'only'} "
                f"for format_cell = 'pouch' (got format_cell = {self.format_cell!r}, "
                f"width_cell_meters = {self.width_cell_meters})")
        if self.temp_charge_full_celsius <= self.temp_charge_zero_celsius:
            raise ParameterError(
                f"BatteryParameters: temp_charge_full_celsius = {self.temp_charge_full_celsius:g} must be above "
                f"temp_charge_zero_celsius = {self.temp_charge_zero_celsius:g}")
        n = float(pack.cells_total)
        area_cool = n * self.area_cell_side_square_meters * self.contact_fraction_side_area
        area_air = self.area_bottom_square_meters
        length = self.length_underbody_flow_meters
        # forced convection over the pack floor, G_f = A h_f with h_f = (k/L) 0.037 Re_L^0.8 Pr^(1/3) and
        # Re_L = r v L / nu: G_f = forced_coefficient * |v|^0.8 (conductance_air_watts_per_kelvin)
        forced = (area_air * self.thermal_conductivity_air_watts_per_meter_kelvin / length * 0.037
                  * (self.ratio_underbody_air_speed * length / self.kinematic_viscosity_air_square_meters_per_second)
                  ** 0.8 * self.prandtl_air ** (1.0 / 3.0))
        return BatteryConstants(
            capacitance=n * self.mass_cell_kilograms * self.specific_heat_cell_joules_per_kilogram_kelvin,
            number_cells=n,
            resistance_cell=self.resistance_cell_ohms,
            entropy_coefficient=self.entropy_coefficient_volts_per_kelvin,
            conductance_air=self.h_air_watts_per_square_meter_kelvin * self.area_bottom_square_meters,
            conductance_coolant=self.h_coolant_watts_per_square_meter_kelvin * area_cool,
            specific_heat_coolant=(fluids or FluidParameters()).specific_heat_coolant_joules_per_kilogram_kelvin,
            capacitance_coolant_loop=self.capacitance_coolant_loop_joules_per_kelvin,
            conductance_forced_coefficient=forced,
            resistance_enclosure=self.resistance_enclosure_square_meter_kelvin_per_watt / area_air
            if area_air > 0.0 else 0.0,
            cells_in_series=float(pack.bricks_in_series),
            cells_in_parallel=float(pack.cells_per_brick),
            ocv_soc=np.array([x for x, _ in OCV_CELL_TABLE]),
            ocv_volts=np.array([v for _, v in OCV_CELL_TABLE]),
            resistance_soc=np.array([x for x, _ in RESISTANCE_SOC_FACTOR_TABLE]),
            resistance_factor=np.array([f for _, f in RESISTANCE_SOC_FACTOR_TABLE]),
            activation_temperature=self.activation_energy_resistance_joules_per_mole / GAS_CONSTANT,
            voltage_cell_min=self.voltage_cell_min_volts,
            current_charge_max_cell=self.c_rate_charge_max_per_hour * pack.capacity_cell_amp_hours,
            temp_charge_zero=self.temp_charge_zero_celsius + 273.15,
            temp_charge_full=self.temp_charge_full_celsius + 273.15,
            coolant_loop=1.0 if self.pack_cooling == "liquid" else 0.0,
        )

    @property
    def area_cell_side_square_meters(self) -> float:
        """Side area of one cell: ``pi d h`` (cylindrical) or both faces ``2 h w`` (pouch), m² (Eq. 16)."""
        if self.format_cell == "pouch":
            return 2.0 * self.height_cell_meters * (self.width_cell_meters or 0.0)
        return math.pi * self.diameter_cell_meters * self.height_cell_meters


class BatteryConstants(NamedTuple):
    """Derived battery constants (SI)."""

    capacitance: float  # m_bat c_bat, J/K
    number_cells: float
    resistance_cell: float  # ohm
    entropy_coefficient: float  # dU_OC/dT, V/K
    conductance_air: float  # h_bat,air A_bat,air of the parked car (natural convection), W/K (Eq. 15)
    conductance_coolant: float  # h_bat,cool A_bat,cool, W/K (Eq. 16)
    specific_heat_coolant: float  # J/(kg K)
    capacitance_coolant_loop: float  # coolant, plates, chiller and PTC core of the pack loop, J/K
    conductance_forced_coefficient: float  # A (k/L) 0.037 (r L/nu)^0.8 Pr^(1/3), W/K per (m/s)^0.8
    resistance_enclosure: float  # R''_enclosure / A_bat,air, K/W
    cells_in_series: float  # bricks in series
    cells_in_parallel: float  # cells per brick
    ocv_soc: np.ndarray  # OCV_CELL_TABLE: state of charge
    ocv_volts: np.ndarray  # and the cell's open-circuit voltage, V
    resistance_soc: np.ndarray  # RESISTANCE_SOC_FACTOR_TABLE: state of charge
    resistance_factor: np.ndarray  # and the factor on the mid-SOC resistance
    activation_temperature: float  # E_a / R_g, K
    voltage_cell_min: float  # discharge cut-off, V
    current_charge_max_cell: float  # charge current accepted by a warm cell, A
    temp_charge_zero: float  # no charge current at or below, K
    temp_charge_full: float  # full charge current at or above, K
    coolant_loop: float  # 1: liquid loop with PTC and chiller; 0: passive air-cooled pack (pack_cooling)


#: Molar gas constant, J/(mol K).
GAS_CONSTANT = 8.314462618
#: Reference temperature of ``resistance_cell_ohms``, K.
TEMP_RESISTANCE_REFERENCE_KELVIN = 298.15


class BatteryStep(NamedTuple):
    """Result of :func:`battery_step` (K and W; heat flows positive into the pack)."""

    temp_battery_kelvin: float
    q_generation_watts: float  # Eqs. (13)-(14)
    q_air_watts: float  # Eq. (15)
    q_coolant_watts: float  # Eq. (16)
    temp_coolant_out_kelvin: float


@njit
def battery_heat_generation_watts(current_cell_amps, resistance_cell_ohms, temp_battery_k, const):
    """Bernardi heat generation of the pack, Eqs. (13)-(14), with a signed current.

    Parameters
    ----------
    current_cell_amps : float
        Cell current, A: positive on discharge, negative on charge and
        regeneration (:func:`battery_electrical`; the paper's Eq. 14 takes
        ``I = P_bat / (N V_cell)``).
    resistance_cell_ohms : float
        Cell resistance at the pack temperature and state of charge
        (:func:`cell_resistance_ohms`).
    temp_battery_k : float
        Pack temperature, K.
    const : BatteryConstants

    Returns
    -------
    float
        ``N (I^2 R - I T dU/dT)``, W.  The Joule part ``N I^2 R`` is never
        negative and equals the loss the equivalent circuit charges to the
        state of charge; the reversible part ``-N I T dU/dT`` has the sign
        of ``-I dU/dT``: with ``dU/dT < 0`` it heats on discharge and cools
        on charge.  (The paper uses ``|P_bat|`` in Eq. 14, which makes the
        reversible part always heat; see the module docstring.)
    """
    i = current_cell_amps
    return const.number_cells * i * (i * resistance_cell_ohms - temp_battery_k * const.entropy_coefficient)


@njit(reference_counts=False)
def cell_open_circuit_volts(soc, const):
    """Open-circuit voltage of a cell at a state of charge (:data:`OCV_CELL_TABLE`), V."""
    return interp_linear(soc, const.ocv_soc, const.ocv_volts)


@njit(reference_counts=False)
def cell_resistance_ohms(temp_battery_k, soc, const):
    """Cell resistance ``R_25 exp(E_a/R_g (1/T - 1/T_25)) f(SOC)``, ohm (Arrhenius; :data:`RESISTANCE_SOC_FACTOR_TABLE`)."""
    arrhenius = math.exp(const.activation_temperature * (1.0 / temp_battery_k - 1.0 / TEMP_RESISTANCE_REFERENCE_KELVIN))
    return const.resistance_cell * arrhenius * interp_linear(soc, const.resistance_soc, const.resistance_factor)


class BatteryElectrical(NamedTuple):
    """Result of :func:`battery_electrical` (pack values; W, A, V, ohm; positive = discharge)."""

    pwr_terminal_watts: float  # delivered at the terminals, within the limits
    pwr_loss_watts: float  # N I^2 R, charged to the state of charge and heating the pack
    pwr_chemical_watts: float  # N I U = terminal + loss: the rate the state of charge loses energy
    pwr_regen_refused_watts: float  # charge power offered beyond the charge limit (to the friction brakes), >= 0
    pwr_discharge_unmet_watts: float  # power asked beyond the discharge limit, >= 0
    current_cell_amps: float
    resistance_cell_ohms: float
    voltage_terminal_volts: float  # pack terminal voltage
    current_pack_amps: float
    pwr_charge_max_watts: float  # charge (regeneration) limit at the terminals
    pwr_discharge_max_watts: float  # discharge limit at the terminals


@njit(reference_counts=False)
def battery_electrical(pwr_demand_watts, temp_battery_k, soc, const):
    """The pack as an equivalent circuit for one step: current, losses and power limits.

    Every cell is ``U(SOC)`` behind ``R(T, SOC)`` (:func:`cell_open_circuit_volts`,
    :func:`cell_resistance_ohms`); all ``N`` cells carry the same current.

    * discharge limit: the terminal voltage may not fall below the cut-off,
      ``U - I R >= V_min``, so ``P_max = V_min (U - V_min) / R`` per cell
      (or the matched-load maximum ``U^2 / (4 R)`` if ``V_min < U / 2``);
    * charge limit: the current the cell accepts,
      ``I_chg = c_max Q f(T)`` with ``f`` rising linearly from 0 at
      ``temp_charge_zero`` to 1 at ``temp_charge_full``; the terminal power
      it absorbs is ``I_chg (U + I_chg R)``;
    * within the limits ``P = I (U - I R)`` gives
      ``I = 2 P / (U + sqrt(U^2 - 4 R P))`` and the chemical power
      ``I U = P + I^2 R``.

    Parameters
    ----------
    pwr_demand_watts : float
        Terminal power asked of the pack (traction, auxiliaries and TMS), W,
        positive on discharge.
    temp_battery_k : float
        Pack temperature at the start of the step, K (it sets the resistance
        of the step; the pack temperature is advanced afterwards with the
        same current, :func:`battery_step`).
    soc : float
        State of charge at the start of the step (energy fraction).
    const : BatteryConstants

    Returns
    -------
    BatteryElectrical
        ``pwr_terminal = demand + regen_refused - discharge_unmet`` and
        ``pwr_chemical = pwr_terminal + pwr_loss``.
    """
    n = const.number_cells
    u = cell_open_circuit_volts(soc, const)
    r = cell_resistance_ohms(temp_battery_k, soc, const)
    v_min = const.voltage_cell_min
    if u <= v_min:
        p_dis_max = 0.0
    elif 2.0 * v_min >= u:
        p_dis_max = v_min * (u - v_min) / r
    else:
        p_dis_max = u * u / (4.0 * r)
    span = const.temp_charge_full - const.temp_charge_zero
    f = min(max((temp_battery_k - const.temp_charge_zero) / span, 0.0), 1.0)
    i_chg = f * const.current_charge_max_cell
    p_chg_max = i_chg * (u + i_chg * r)
    p = pwr_demand_watts / n
    refused = unmet = 0.0
    if p > p_dis_max:
        unmet = p - p_dis_max
        p = p_dis_max
    elif p < -p_chg_max:
        refused = -p_chg_max - p
        p = -p_chg_max
    i = 2.0 * p / (u + math.sqrt(max(u * u - 4.0 * r * p, 0.0)))
    loss = i * i * r
    return BatteryElectrical(p * n, loss * n, (p + loss) * n, refused * n, unmet * n, i, r,
                             const.cells_in_series * (u - i * r), i * const.cells_in_parallel, p_chg_max * n,
                             p_dis_max * n)


@njit
def conductance_air_watts_per_kelvin(speed_meters_per_second, const):
    """Conductance from the pack to the underbody air, ``h_bat,air(v) A_bat,air`` of Eq. (15), W/K.

    Natural convection of the parked car, ``G_n = h_n A`` (the paper's
    constant coefficient), combined with forced convection of the underbody
    flow by the Churchill-Usagi rule for mixed convection with exponent 3
    (Incropera et al. 2007, Sec. 9.9):

    ``G = (G_n^3 + G_fe^3)^(1/3)``, ``G_fe = G_f / (1 + G_f R''/A)``,

    where ``G_f = A (k/L) 0.037 Re_L^0.8 Pr^(1/3)`` is the average
    coefficient of a flat plate with a turbulent boundary layer from its
    leading edge (Incropera et al. 2007, Sec. 7.2.4, with ``Re_x,c -> 0``:
    the underbody flow reaches the pack already turbulent, tripped by the
    front of the car), ``Re_L = r |v| L / nu`` with the underbody speed a
    fraction ``r`` of the driving speed, and ``R''`` the area-specific
    resistance of the pack floor between the cells and the flow.  ``G`` is
    ``G_n`` at ``v = 0`` and rises monotonically with the speed towards
    ``(G_n^3 + (A/R'')^3)^(1/3)``.  The rule combines effective
    coefficients: ``h_n`` is the paper's cell-to-air value of the parked car
    (its enclosure included), and only the forced term is put in series with
    the enclosure; a wholly series form, ``1 / (R'' + 1/h_ext(v))``, would
    change the parked value the paper and its calibration define.

    Parameters
    ----------
    speed_meters_per_second : float
        Vehicle speed, m/s (negative values are treated as their magnitude).
    const : BatteryConstants
    """
    g_n = const.conductance_air
    v = abs(speed_meters_per_second)
    if v <= 0.0 or const.conductance_forced_coefficient <= 0.0:
        return g_n
    g_f = const.conductance_forced_coefficient * v ** 0.8
    g_fe = g_f / (1.0 + g_f * const.resistance_enclosure)
    return (g_n * g_n * g_n + g_fe * g_fe * g_fe) ** (1.0 / 3.0)


@njit
def conductance_air_series(speed_meters_per_second, const, out):
    """:func:`conductance_air_watts_per_kelvin` of each sample of ``speed_meters_per_second`` into ``out``, W/K.

    A drive's series for a pack's constants does not change between runs (the co-simulation computes it once
    per drive and pack and keeps it).
    """
    for i in range(speed_meters_per_second.shape[0]):
        out[i] = conductance_air_watts_per_kelvin(speed_meters_per_second[i], const)


@njit
def battery_step(temp_battery_k, current_cell_amps, resistance_cell_ohms, temp_amb_k, speed_meters_per_second,
                 mass_flow_coolant_kgps, temp_coolant_in_k, dt_s, const):
    """Advance the pack temperature by one step, Eq. (12) (forward Euler).

    Parameters
    ----------
    temp_battery_k : float
        Pack temperature at the start of the step, K.
    current_cell_amps, resistance_cell_ohms : float
        Cell current (positive on discharge) and resistance of the step
        (:func:`battery_electrical`), which set the heat generation of
        Eqs. (13)-(14) (:func:`battery_heat_generation_watts`).
    temp_amb_k : float
        Air temperature under the vehicle floor, K (Eq. 15).
    speed_meters_per_second : float
        Vehicle speed, m/s: sets the underbody convection of Eq. (15)
        (:func:`conductance_air_watts_per_kelvin`).
    mass_flow_coolant_kgps : float
        Coolant mass flow, kg/s (0 = pump off).
    temp_coolant_in_k : float
        Coolant inlet temperature, K.
    dt_s : float
        Time step, s (stable for dt << C / (m_dot c + hA_air); ~170 s at
        0.3 kg/s with the defaults).
    const : BatteryConstants

    Returns
    -------
    BatteryStep
        New temperature and the heat flows of the step;
        ``C (T_new - T) = (q_gen + q_air + q_cool) dt``.
    """
    return battery_step_at_conductance(temp_battery_k, current_cell_amps, resistance_cell_ohms, temp_amb_k,
                                       conductance_air_watts_per_kelvin(speed_meters_per_second, const),
                                       mass_flow_coolant_kgps, temp_coolant_in_k, dt_s, const)


@njit
def battery_step_at_conductance(temp_battery_k, current_cell_amps, resistance_cell_ohms, temp_amb_k,
                                conductance_air_watts_per_kelvin, mass_flow_coolant_kgps, temp_coolant_in_k, dt_s,
                                const):
    """:func:`battery_step` with the underbody conductance of Eq. (15) given, W/K, instead of the speed.

    The co-simulation takes each step's conductance from a series computed once per drive and pack
    (:func:`conductance_air_series`): it depends on the speed and the pack's constants only.
    """
    q_gen = battery_heat_generation_watts(current_cell_amps, resistance_cell_ohms, temp_battery_k, const)
    q_air = conductance_air_watts_per_kelvin * (temp_amb_k - temp_battery_k)
    if mass_flow_coolant_kgps > 0.0:
        c_dot = mass_flow_coolant_kgps * const.specific_heat_coolant
        q_cool = effectiveness(const.conductance_coolant, c_dot) * c_dot * (temp_coolant_in_k - temp_battery_k)
        t_out = temp_coolant_in_k - q_cool / c_dot
    else:
        q_cool = 0.0
        t_out = temp_battery_k
    t_new = temp_battery_k + (q_gen + q_air + q_cool) * dt_s / const.capacitance
    return BatteryStep(t_new, q_gen, q_air, q_cool, t_out)


@njit
def coolant_loop_step(temp_loop_k, q_into_loop_watts, q_to_pack_watts, dt_s, const):
    """Advance the pack's coolant loop (coolant, plates, chiller and PTC core) by one step.

    ``C_loop (T_new - T) = (q_in - q_pack) dt``: the PTC heat (positive) or
    the chiller duty (negative) goes into the loop, and the pack takes
    ``q_pack`` from it (:func:`battery_step` with the loop temperature as the
    coolant inlet, Eq. 16).

    Parameters
    ----------
    temp_loop_k : float
        Loop temperature at the start of the step, K.
    q_into_loop_watts : float
        PTC heat minus chiller duty, W.
    q_to_pack_watts : float
        Heat from the coolant into the pack, W (``BatteryStep.q_coolant_watts``).
    dt_s : float
        Time step, s.
    const : BatteryConstants

    Returns
    -------
    float
        Loop temperature at the end of the step, K.
    """
    return temp_loop_k + (q_into_loop_watts - q_to_pack_watts) * dt_s / const.capacitance_coolant_loop


@njit
def chiller_request(mass_flow_coolant_kgps, temp_loop_k, temp_chiller_supply_k, const):
    """Coolant flow and heat the chiller must remove to cool the pack loop (Eq. 16).

    The loop coolant (at ``temp_loop_k``, :func:`coolant_loop_step`) passes
    the chiller and should leave it at the chiller supply temperature:
    ``q = m_dot c (T_loop - T_supply)``.

    Parameters
    ----------
    mass_flow_coolant_kgps : float
        Coolant flow commanded by the battery PID, kg/s.
    temp_loop_k, temp_chiller_supply_k : float
        Loop and chiller coolant-supply temperatures, K.
    const : BatteryConstants

    Returns
    -------
    tuple of float
        ``(mass_flow_kgps, q_chiller_watts, temp_coolant_return_kelvin)``:
        the coolant returns to the chiller at the loop temperature.
        ``(0, 0, T_loop)`` when the flow is negligible (< 1e-4 kg/s) or the
        loop is not warmer than the supply.
    """
    if mass_flow_coolant_kgps > 1e-4 and temp_loop_k > temp_chiller_supply_k:
        q = mass_flow_coolant_kgps * const.specific_heat_coolant * (temp_loop_k - temp_chiller_supply_k)
        return mass_flow_coolant_kgps, q, temp_loop_k
    return 0.0, 0.0, temp_loop_k


@njit
def ptc_heater_command(heater_on, temp_battery_k, temp_target_k, temp_restart_k,
                       pwr_rated_watts, mass_flow_coolant_kgps):
    """PTC heater in the battery coolant loop (paper policy: preheat the pack to 20 °C).

    The heater runs at its rated power with the battery pump at full flow
    until the pack reaches ``temp_target_k``, and restarts when the pack has
    cooled below ``temp_restart_k`` (:func:`evtms.components.control.hysteresis`).

    Returns
    -------
    tuple
        ``(heater_on, pwr_ptc_watts, mass_flow_coolant_kgps)``.
    """
    on = hysteresis(heater_on, temp_battery_k, temp_restart_k, temp_target_k, False)
    if on:
        return on, pwr_rated_watts, mass_flow_coolant_kgps
    return on, 0.0, 0.0


class CoolantCommand(NamedTuple):
    """Result of :func:`battery_coolant_command`."""

    ptc_on: bool
    chiller_on: bool
    pwr_ptc_watts: float
    mass_flow_coolant_kgps: float
    q_chiller_request_watts: float  # heat the chiller should take from the loop
    temp_coolant_return_k: float  # coolant entering the chiller


@njit(reference_counts=False)
def battery_coolant_command(ptc_on, chiller_on, cabin_heating, temp_battery_k, temp_loop_k, pid_state, dt_s, ctl,
                            const):
    """The pack's thermal control for one step: PTC heater, chiller or pump overrun.

    The PTC follows the battery policy's hysteresis (:func:`ptc_heater_command`);
    the chiller runs, with its PID on the coolant flow (:func:`chiller_request`),
    from ``temp_battery_chiller_on`` down to the set point while neither the
    PTC nor cabin heating is on; otherwise the pump runs on at full flow until
    the loop is within ``temp_pump_overrun_kelvin`` of the pack.

    Parameters
    ----------
    ptc_on, chiller_on : bool
        The previous step's switch states.
    cabin_heating : bool
        The heat pump heats the cabin this step (the chiller then stays off).
    temp_battery_k, temp_loop_k : float
        Pack and coolant-loop temperatures, K.
    pid_state : numpy.ndarray
        State of the battery PID (:func:`evtms.components.control.pid_state`), updated in place.
    dt_s : float
        Time step, s.
    ctl : evtms.components.control.ControlConstants
    const : BatteryConstants

    Returns
    -------
    CoolantCommand
    """
    if const.coolant_loop == 0.0:  # a passive pack: no heater, no chiller, no pump
        return CoolantCommand(False, False, 0.0, 0.0, 0.0, temp_loop_k)
    m_max = ctl.mass_flow_battery_coolant_max_kilograms_per_second
    ptc_on, p_ptc, m = ptc_heater_command(ptc_on, temp_battery_k, ctl.temp_ptc_target_kelvin,
                                          ctl.temp_ptc_restart_kelvin, ctl.pwr_ptc_rated_watts, m_max)
    chiller_on = (not ptc_on and not cabin_heating
                  and hysteresis(chiller_on, temp_battery_k, ctl.temp_battery_setpoint_kelvin,
                                 ctl.temp_battery_chiller_on_kelvin, True))
    q_req = 0.0
    t_ret = temp_loop_k
    if chiller_on:
        m_cmd = pid_update(ctl.pid_battery, pid_state, ctl.temp_battery_setpoint_kelvin, temp_battery_k, dt_s)
        m, q_req, t_ret = chiller_request(m_cmd, temp_loop_k, ctl.temp_chiller_supply_kelvin, const)
    elif not ptc_on and abs(temp_loop_k - temp_battery_k) > ctl.temp_pump_overrun_kelvin:
        m = m_max  # pump overrun: hand the loop's heat (or cold) on to the pack
    return CoolantCommand(ptc_on, chiller_on, p_ptc, m, q_req, t_ret)
