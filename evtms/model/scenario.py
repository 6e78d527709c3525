"""Scenario: everything one simulation needs, as one frozen, validated value.

Every field is declared with :func:`evtms.core.parameters.param` (unit, bounds or
choices, source, command-line flag and help); the ``evtms simulate`` flags,
their help and their error messages are read from these declarations.
``None`` means "the season's default" (paper, "Parametric sensitivity
analysis": summer 35 °C, 800 W/m² direct, one driver, absorptivity 0.5,
transmittance 0.5; winter −5 °C, no direct, 200 W/m² diffuse).

The season only presets these boundary conditions.  Whether the cabin and
the battery are heated, cooled, ventilated or left idle is decided during
the run from their temperatures (:mod:`evtms.components.control`), at any ambient.
Thermal management is on unless ``thermal_management="off"`` or the
``off`` preset (which keeps the old meaning: 25 °C, no sun, thermal
management off) is chosen.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from evtms.core import paper
from evtms.components.control import BATTERY_POLICIES as _BATTERY_POLICIES
from evtms.components.road import pressure_standard_atmosphere_pascal
from evtms.model.cycles import CYCLES
from evtms.core.parameters import ParameterError, ParameterSet, check_range, param
from evtms.model.vehicles import architecture_of
from evtms.model.whr import (GENE_NAMES, HYSTERESIS_MIN_KELVIN, Q_WHR_BOUNDS_WATTS, TEMP_MOTOR_REF_CELSIUS,
                             rule_choice, s1_bounds)

__all__ = ["Scenario", "AUTO", "WHR_AUTO_FIELDS", "SEASONS", "WHR_STRATEGIES", "THERMAL_MANAGEMENT", "SEASON_DEFAULTS", "FLAGS", "BOUNDS"]

SEASONS = ("neutral", "summer", "winter", "off")
WHR_STRATEGIES = ("S0", "S1", "S2")
THERMAL_MANAGEMENT = ("on", "off")
BATTERY_POLICIES = tuple(_BATTERY_POLICIES)

#: Season reference conditions (paper, "Parametric sensitivity analysis").
#: The paper gives no diffuse irradiance for summer; we use 0 W/m² so that
#: the summer solar gain is the stated 800 W/m² direct only. ``neutral``
#: is 25 °C without sun; ``off`` is the same with thermal management off.
_NEUTRAL = dict(temp_amb_celsius=25.0, solar_direct_watts_per_square_meter=0.0,
                solar_diffuse_watts_per_square_meter=0.0)
SEASON_DEFAULTS: dict[str, dict[str, float]] = {
    "neutral": _NEUTRAL,
    "off": _NEUTRAL,
    "summer": dict(temp_amb_celsius=paper.value("temp_amb_summer_celsius"),
                   solar_direct_watts_per_square_meter=paper.value("solar_direct_summer_watts_per_square_meter"),
                   solar_diffuse_watts_per_square_meter=0.0),
    "winter": dict(temp_amb_celsius=paper.value("temp_amb_winter_celsius"),
                   solar_direct_watts_per_square_meter=0.0,
                   solar_diffuse_watts_per_square_meter=paper.value("solar_diffuse_winter_watts_per_square_meter")),
}

#: Ambient range of the thermal models (°C).
_T_AMB_BOUNDS = (-40.0, 55.0)

_SEASON_NOTE = "default: the season's"

#: Value of a WHR parameter that asks for the fitted rule of the WHR map (:func:`evtms.model.whr.rule_parameters`).
AUTO = "auto"
#: WHR parameters that accept :data:`AUTO`.
WHR_AUTO_FIELDS = ("temp_whr_on_celsius", "temp_whr_off_celsius", "q_whr_watts")


@dataclasses.dataclass(frozen=True)
class Scenario(ParameterSet):
    """One simulation case.

    Parameters
    ----------
    season : {"neutral", "summer", "winter", "off"}
        Preset of the boundary conditions (ambient, sun); ``off`` = the
        neutral preset with thermal management off (passive thermal nodes).
    thermal_management : {"on", "off"}, optional
        Default: on, except for ``season="off"``.
    battery_policy : {"paper", "cold-only"}
        When the coolant PTC heats the pack: ``paper`` to 20 °C from every
        start below it (restart below 17 °C); ``cold-only`` only below 5 °C,
        to 10 °C (:class:`evtms.components.control.ControlParameters`).
    temp_amb_celsius, solar_direct_watts_per_square_meter, solar_diffuse_watts_per_square_meter : float, optional
        Ambient and irradiance; ``None`` takes the season default.  The
        ambient also sets the road load (air density, tyres,
        :mod:`evtms.components.road`).
    altitude_meters : float
        Altitude above sea level (default 0): the standard-atmosphere
        pressure sets the air density of the aerodynamic drag (and the pressure of the humid-air relations).
    relative_humidity_percent : float, optional
        Ambient relative humidity.  ``None`` (default) is dry air, the paper's
        assumption: no latent loads, no anti-fog fresh air, no coil frost, and
        the paper presets are unchanged.  A value turns on the humid-air model
        (:mod:`evtms.components.humid_air`): occupants' moisture, evaporator
        dehumidification, anti-fog fresh air in heating, outdoor-coil frost and
        defrost; the occupants' heat of Eq. (11) is then split into its sensible
        part and the latent part of their moisture.
    occupants : int
        Persons on board including the driver (default 1).
    absorptivity, transmittance : float
        Shell solar absorptivity α_sh (Eq. 2) and window transmittance τ_w (Eq. 8).
    cycle : {"wltc3b", "udds", "hwfet", "parked"}
        Drive cycle; ``repeats`` back to back (paper: WLTC twice, 3600 s).
    repeats : int
        Laps of the cycle (default 2).
    duration_seconds : float, optional
        Length of the ``parked`` case (default 3600 s).
    vehicle : str
        ``"model3-sr"``, a FASTSim vehicle resource name, or a YAML path.
    thermal_set : str, optional
        The car's thermal architecture and values (:mod:`evtms.model.vehicles`): a shipped set's name or a
        ``.toml`` path; default: the vehicle's own set (a vehicle without one runs with the Model 3 SR set
        scaled to it, with a warning).  S1 and S2 are input errors where the set has no motor heat recovery.
    whr : {"S0", "S1", "S2"}
        Motor waste-heat-recovery strategy, active while the heat pump heats the cabin.
    temp_whr_on_celsius, temp_whr_off_celsius : float, optional
        S1 hysteresis thresholds, T_on ∈ [T_amb+3, 75], T_off ∈ [T_amb, T_on−3].
    q_whr_watts : float, optional
        S2 regulated recovery heat, 100–700 W.

        Each of the three WHR parameters may be ``"auto"``: the value is taken
        from the rule fitted to the WHR map (``whr_rule.json`` of the package's data,
        :func:`evtms.model.whr.rule_choice`) for the scenario's ambient,
        cycle and laps (a cold start); the chosen numbers replace ``"auto"`` in
        the fields, and :meth:`resolved` (hence ``summary["scenario"]``) lists
        the fields that came from the rule under ``whr_parameters_from_rule``.
        The rule is clamped to its fitted domain and T_on to what the motor
        reaches; where it did worse than S0 in its own leave-one-out
        evaluation and every gene is ``"auto"``, the scenario runs S0
        (``whr`` becomes ``"S0"``).  Each clamp or fallback is stated in
        ``whr_rule_note`` of :meth:`resolved`.

    Raises
    ------
    evtms.ParameterError
        Any field of the wrong type or outside its range, or an inconsistent
        combination (one line naming the field, e.g. ``Scenario.temp_whr_off_celsius``, and what is
        allowed; the command line shows the flag, ``--t-off``, instead).
    """

    season: str = param("neutral", unit="", choices=SEASONS, flag="--season",
                        help="preset of ambient and sun (neutral = 25 C, no sun); the controller decides heating "
                             "or cooling; off = neutral with thermal management off",
                        source="paper, 'Driving range assessment': summer and winter reference cases")
    thermal_management: str | None = param(
        None, unit="", choices=THERMAL_MANAGEMENT, optional=True, flag="--thermal-management",
        help="cabin and battery climate control (default: on, off for --season off)",
        source="a choice of the study; the no-TMS range is always reported as range_no_tms_miles")
    battery_policy: str = param(
        "paper", unit="", choices=BATTERY_POLICIES, flag="--battery-policy",
        help="coolant PTC: paper = to 20 C from any start below it; cold-only = below 5 C, to 10 C",
        source="paper: PTC preheats the pack to 20 °C; cold-only: heat only where Li-ion power fades "
               "(Pesaran 2001, NREL/CP-540-30712)")
    temp_amb_celsius: float | None = param(
        None, unit="°C", bounds=_T_AMB_BOUNDS, optional=True, flag="--t-amb", metavar="C",
        help=f"ambient temperature ({_SEASON_NOTE}: 25 off, 35 summer, -5 winter)",
        source="range of the air and refrigerant property fits; paper: 35 °C summer, −5 °C winter")
    solar_direct_watts_per_square_meter: float | None = param(
        None, unit="W/m2", bounds=(0.0, 1400.0), optional=True, flag="--solar-direct", metavar="W/M2",
        help=f"direct irradiance on the horizontal ({_SEASON_NOTE}: 800 summer, else 0)",
        source="solar constant 1361 W/m² bounds it; paper: 800 W/m² summer")
    solar_diffuse_watts_per_square_meter: float | None = param(
        None, unit="W/m2", bounds=(0.0, 1000.0), optional=True, flag="--solar-diffuse", metavar="W/M2",
        help=f"diffuse irradiance ({_SEASON_NOTE}: 200 winter, else 0)",
        source="paper: 200 W/m² diffuse in winter; none stated for summer (0 used)")
    occupants: int = param(1, unit="persons", bounds=(0, 5), integer=True, flag="--occupants", metavar="N",
                           help="persons on board including the driver",
                           source="paper: one driver; five seats in the Model 3")
    absorptivity: float = param(0.5, unit="", bounds=(0.0, 1.0), flag="--absorptivity", metavar="A",
                                help="shell solar absorptivity alpha_sh (Eq. 2)",
                                source="paper, Eq. (2): grey vehicle, alpha_sh = 0.5")
    transmittance: float = param(0.5, unit="", bounds=(0.0, 1.0), flag="--transmittance", metavar="T",
                                 help="window solar transmittance tau_w (Eq. 8)",
                                 source="paper, 'Parametric sensitivity analysis': tau_w = 0.5")
    cycle: str = param("wltc3b", unit="", choices=CYCLES, flag="--cycle",
                       help="drive cycle (parked = standstill for --duration)",
                       source="paper: WLTC Class 3b; UDDS and HWFET from FASTSim")
    repeats: int = param(2, unit="laps", bounds=(1, 100), integer=True, flag="--repeats", metavar="N",
                         help="laps of the cycle driven back to back",
                         source="paper: WLTC driven twice, 3600 s")
    duration_seconds: float | None = param(
        None, unit="s", bounds=(1.0, 86400.0), optional=True, flag="--duration", metavar="S",
        help="length of --cycle parked (default 3600)", source="one day at most")
    vehicle: str = param("model3-sr", unit="", flag="--vehicle", metavar="NAME",
                         help="model3-sr, a FASTSim vehicle resource name, or a FASTSim YAML path: the powertrain "
                              "and its thermal set (evtms vehicles lists them)",
                         source="paper: Tesla Model 3 Standard Range (FASTSim 2022 Model 3 RWD file)")
    whr: str = param("S0", unit="", choices=WHR_STRATEGIES, flag="--whr",
                     help="motor waste-heat recovery while the heat pump heats: S0 none, S1 hysteresis, S2 regulated",
                     source="paper, 'WHR mode definition'")
    temp_whr_on_celsius: float | None = param(
        None, unit="°C", bounds=(_T_AMB_BOUNDS[0] + HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS), optional=True,
        flag="--t-on", metavar="C",
        help=f"S1 motor temperature that starts recovery, in [T_amb+{HYSTERESIS_MIN_KELVIN:g}, "
             f"{TEMP_MOTOR_REF_CELSIUS:g}], or auto (the WHR map's rule)",
        source="paper, 'Constraints': T_amb + 3 K ≤ T_on ≤ 75 °C")
    temp_whr_off_celsius: float | None = param(
        None, unit="°C", bounds=(_T_AMB_BOUNDS[0], TEMP_MOTOR_REF_CELSIUS - HYSTERESIS_MIN_KELVIN), optional=True,
        flag="--t-off", metavar="C",
        help=f"S1 motor temperature that stops recovery, in [T_amb, T_on-{HYSTERESIS_MIN_KELVIN:g}], or auto",
        source="paper, 'Constraints': T_amb ≤ T_off ≤ T_on − 3 K")
    q_whr_watts: float | None = param(
        None, unit="W", bounds=Q_WHR_BOUNDS_WATTS, optional=True, flag="--q-whr", metavar="W",
        help="S2 regulated recovery heat, or auto (the WHR map's rule)", source="paper, 'Constraints': 100 W ≤ Q_whr ≤ 700 W")
    altitude_meters: float = param(
        0.0, unit="m", bounds=(-500.0, 5000.0), flag="--altitude", metavar="M",
        help="altitude above sea level: the standard-atmosphere pressure sets the air density of the drag",
        source="International Standard Atmosphere (ISO 2533); roads from the Dead Sea (-430 m) to the highest "
               "passes driven (~5000 m)")
    relative_humidity_percent: float | None = param(
        None, unit="%", bounds=(0.0, 100.0), optional=True, flag="--relative-humidity", metavar="RH",
        help="ambient relative humidity; turns on the humid-air model (latent loads, anti-fog fresh air, "
             "coil frost). Default: dry air, as the paper",
        source="relative humidity is 0-100 % by definition (ASHRAE Handbook Fundamentals 2017, ch. 1); "
               "the paper's presets ignore humidity")
    thermal_set: str | None = param(
        None, unit="", optional=True, text=True, flag="--thermal-set", metavar="NAME|PATH",
        help="the car's thermal architecture and values: a shipped set (evtms vehicles) or a .toml file "
             "(default: the vehicle's own set)",
        source="evtms/data/vehicles: one set per car, values with sources (evtms.model.vehicles)")

    def __post_init__(self) -> None:
        auto = tuple(n for n in WHR_AUTO_FIELDS
                     if isinstance(getattr(self, n), str) and getattr(self, n).strip().lower() == AUTO)
        for name in auto:
            object.__setattr__(self, name, None)
        super().__post_init__()
        if self.duration_seconds is not None and self.cycle != "parked":
            raise ParameterError(f"{self.label('duration_seconds')} applies to {self.setting('cycle', 'parked')} only")
        if self.duration_seconds is not None and self.duration_seconds != round(self.duration_seconds):
            raise ParameterError(f"{self.setting('duration_seconds', self.duration_seconds)}: the drive steps in whole "
                                 f"seconds (1 s steps); give a whole number of seconds")
        self._check_architecture()
        if auto:
            self._resolve_auto(auto)
        self._check_whr()

    def _resolve_auto(self, auto: tuple[str, ...]) -> None:
        """Replace the ``"auto"`` WHR parameters by the rule's values for this scenario."""
        needed = GENE_NAMES.get(self.whr, ())
        if any(n not in needed for n in auto):
            raise ParameterError(self._only_for("S2", "q_whr_watts") if "q_whr_watts" in auto
                                 else self._only_for("S1", "temp_whr_on_celsius", "temp_whr_off_celsius"))
        if not self.thermal_management_on:
            raise ParameterError(self._needs_thermal_management())
        missing = [n for n in needed if n not in auto and getattr(self, n) is None]
        if missing:
            raise ParameterError(self._needs_both_thresholds(missing[0], "°C, or auto for both"))
        # the S0 fallback only when every gene is the rule's (a given threshold is the user's decision)
        choice = rule_choice(self.whr, self.temp_amb, self.cycle, self.repeats, fallback=len(auto) == len(needed))
        if choice.note:
            object.__setattr__(self, "_whr_rule_note", f"{self.setting('whr', self.whr)} auto: {choice.note}")
        if choice.strategy == "S0":
            object.__setattr__(self, "whr", "S0")
            object.__setattr__(self, "_whr_from_rule", ())
            return
        chosen = choice.genes
        for name in auto:
            object.__setattr__(self, name, float(chosen[name]))
        if self.whr == "S1" and len(auto) == 1:  # the given threshold stays; the other keeps the hysteresis
            given = next(n for n in needed if n not in auto)
            t_on = self.temp_whr_on_celsius
            t_off = self.temp_whr_off_celsius
            if t_on - t_off < HYSTERESIS_MIN_KELVIN:
                if given == "temp_whr_on_celsius":
                    object.__setattr__(self, "temp_whr_off_celsius", max(self.temp_amb, t_on - HYSTERESIS_MIN_KELVIN))
                else:
                    object.__setattr__(self, "temp_whr_on_celsius",
                                       min(TEMP_MOTOR_REF_CELSIUS, t_off + HYSTERESIS_MIN_KELVIN))
        object.__setattr__(self, "_whr_from_rule", auto)

    def _check_architecture(self) -> None:
        """The thermal set exists and is valid; WHR strategies need a heat pump that can draw the motor's heat."""
        ts = architecture_of(self.vehicle, self.thermal_set)
        if self.whr == "S0":
            return
        hp = ts.config.heat_pump
        if hp.motor_heat_recovery != "available":
            why = ("has no heat pump (resistive cabin heat)" if hp.cabin_heating_source == "resistive"
                   else "has no motor-coolant evaporator")
            raise ParameterError(f"{self.setting('whr', self.whr)}: {self.setting('vehicle', self.vehicle)} "
                                 f"(thermal set {ts.name!r}) {why}, so there is no motor waste heat to recover; "
                                 f"use {self.setting('whr', 'S0')}")

    def _check_whr(self) -> None:
        has_s1 = self.temp_whr_on_celsius is not None or self.temp_whr_off_celsius is not None
        if self.whr != "S0" and not self.thermal_management_on:
            raise ParameterError(self._needs_thermal_management())
        if has_s1 and self.whr != "S1":
            raise ParameterError(self._only_for("S1", "temp_whr_on_celsius", "temp_whr_off_celsius"))
        if self.q_whr_watts is not None and self.whr != "S2":
            raise ParameterError(self._only_for("S2", "q_whr_watts"))
        t_amb = self.temp_amb
        if self.whr == "S1":
            if self.temp_whr_on_celsius is None or self.temp_whr_off_celsius is None:
                missing = "temp_whr_on_celsius" if self.temp_whr_on_celsius is None else "temp_whr_off_celsius"
                raise ParameterError(self._needs_both_thresholds(missing, "°C"))
            (on_lo, on_hi), _ = s1_bounds(t_amb)
            t_on = check_range(self.label("temp_whr_on_celsius"), self.temp_whr_on_celsius, on_lo, on_hi, "°C")
            _, (off_lo, off_hi) = s1_bounds(t_amb, t_on)
            t_off = check_range(self.label("temp_whr_off_celsius"), self.temp_whr_off_celsius, off_lo, off_hi, "°C")
            object.__setattr__(self, "temp_whr_on_celsius", t_on)
            object.__setattr__(self, "temp_whr_off_celsius", t_off)
        if self.whr == "S2" and self.q_whr_watts is None:
            lo, hi = Q_WHR_BOUNDS_WATTS
            raise ParameterError(f"{self.setting('whr', 'S2')} needs {self.label('q_whr_watts')} in [{lo:g}, {hi:g}] W")

    # Messages (field names; the command line shows the flags) --------------
    def _only_for(self, strategy: str, *names: str) -> str:
        fields = "/".join(self.label(n) for n in names)
        return f"{fields} appl{'ies' if len(names) == 1 else 'y'} to {self.setting('whr', strategy)} only"

    def _needs_thermal_management(self) -> str:
        return (f"{self.setting('whr', self.whr)}: waste heat recovery needs thermal management on "
                f"({self.setting('thermal_management', 'on')}, or a season other than off)")

    def _needs_both_thresholds(self, missing: str, allowed: str) -> str:
        return (f"{self.setting('whr', 'S1')} needs both {self.label('temp_whr_on_celsius')} and "
                f"{self.label('temp_whr_off_celsius')} ({allowed}); {self.label(missing)} is missing")

    # Resolved values -------------------------------------------------------
    @property
    def thermal_management_on(self) -> bool:
        """True when the cabin and battery are climate-controlled (``thermal_management`` or the season's default)."""
        if self.thermal_management is None:
            return self.season != "off"
        return self.thermal_management == "on"

    def _default(self, name: str) -> float:
        v = getattr(self, name)
        return SEASON_DEFAULTS[self.season][name] if v is None else float(v)

    @property
    def temp_amb(self) -> float:
        """Ambient temperature in °C after applying the season default."""
        return self._default("temp_amb_celsius")

    @property
    def solar_direct(self) -> float:
        """Direct irradiance in W/m² after applying the season default."""
        return self._default("solar_direct_watts_per_square_meter")

    @property
    def pressure_pascals(self) -> float:
        """Air pressure of the humid-air relations: the standard atmosphere at the altitude, Pa."""
        return pressure_standard_atmosphere_pascal(float(self.altitude_meters))

    @property
    def solar_diffuse(self) -> float:
        """Diffuse irradiance in W/m² after applying the season default."""
        return self._default("solar_diffuse_watts_per_square_meter")

    def resolved(self) -> dict[str, Any]:
        """All fields with season defaults filled in (what the run actually used)."""
        d = self.values()
        d["thermal_management"] = "on" if self.thermal_management_on else "off"
        d["temp_amb_celsius"] = self.temp_amb
        d["solar_direct_watts_per_square_meter"] = self.solar_direct
        d["solar_diffuse_watts_per_square_meter"] = self.solar_diffuse
        auto = getattr(self, "_whr_from_rule", ())
        if auto:
            d["whr_parameters_from_rule"] = list(auto)
        note = getattr(self, "_whr_rule_note", "")
        if note:
            d["whr_rule_note"] = note
        return d


#: Scenario field → command-line flag (read from the declarations).
FLAGS: dict[str, str] = Scenario.flags()

#: Allowed ranges (inclusive) with their units, of the numeric fields (read from the declarations);
#: the S1 limits also depend on the ambient, see :class:`Scenario`.
BOUNDS: dict[str, tuple[float, float, str]] = {
    f.name: (*f.metadata["bounds"], f.metadata["unit"]) for f in dataclasses.fields(Scenario)
    if f.metadata.get("bounds") is not None
}
