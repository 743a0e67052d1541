"""Battery pack and capacity-fade parameters (paper §2.1, Table 1; docs/model_facts.md §3–4)."""

from __future__ import annotations

from dataclasses import dataclass

from ._checks import check_choice, check_nonnegative, check_positive, check_range

AGING_MODELS = ("cordoba2015", "wang2011")


@dataclass(frozen=True)
class BatteryParams:
    """ADVISOR RINT pack built from the ``ESS_LI7_temp`` cell tables. SI units.

    Attributes
    ----------
    n_series_cells : int
        Cells in series (docs/model_facts.md §4.3: 114 → V_oc(0.6) = 412 V ≈ 413 V of Table 1).
    capacity_scale : float
        ADVISOR ``ess_cap_scale``: capacity multiplier on the 7.035 Ah cell (50/7.035 → 50 Ah);
        resistance scales as ``n_series_cells / capacity_scale``.
    temperature_C : float
        Fixed pack temperature (25 °C; tables span 0–41 °C).
    soc_init : float
        Initial state of charge (docs/design.md §4: 0.9).
    soc_min : float, soc_max : float
        Usable SOC window; reaching a limit is flagged and the power is limited.
    max_discharge_power_W : float
        Pack discharge power limit (Table 1: 75 kW).
    max_charge_power_W : float
        Pack charge (regeneration) power limit; the paper is silent, 75 kW is taken.
    cell_voltage_min_V, cell_voltage_max_V : float
        Terminal-voltage limits per cell (ADVISOR file: 2.0 V and 3.9 V).
    """

    n_series_cells: int = 114
    capacity_scale: float = 50.0 / 7.035
    temperature_C: float = 25.0
    soc_init: float = 0.9
    soc_min: float = 0.0
    soc_max: float = 1.0
    max_discharge_power_W: float = 75_000.0
    max_charge_power_W: float = 75_000.0
    cell_voltage_min_V: float = 2.0
    cell_voltage_max_V: float = 3.9

    def __post_init__(self) -> None:
        if not isinstance(self.n_series_cells, int) or self.n_series_cells < 1:
            from ..errors import ParameterError

            raise ParameterError(
                f"BatteryParams.n_series_cells={self.n_series_cells!r} must be an integer >= 1"
            )
        check_positive(self, "capacity_scale", "max_discharge_power_W", "max_charge_power_W",
                       "cell_voltage_min_V", "cell_voltage_max_V")
        check_range(self, "temperature_C", 0.0, 41.0)
        check_range(self, "soc_min", 0.0, 1.0)
        check_range(self, "soc_max", 0.0, 1.0)
        check_range(self, "soc_init", self.soc_min, self.soc_max)
        if self.cell_voltage_min_V >= self.cell_voltage_max_V:
            from ..errors import ParameterError

            raise ParameterError(
                f"BatteryParams.cell_voltage_min_V={self.cell_voltage_min_V} V must be below "
                f"cell_voltage_max_V={self.cell_voltage_max_V} V"
            )


@dataclass(frozen=True)
class AgingParams:
    """Cycle capacity-fade model (paper Eq. 4). Q_loss in % of rated capacity.

    Defaults are Cordoba-Arenas et al. 2015 (J. Power Sources 278, 473–483), as confirmed in
    docs/model_facts.md §3.1; the BEV conventions follow docs/model_facts.md §3.4.

    Attributes
    ----------
    model : str
        ``"cordoba2015"`` (Eq. 4 form, default) or ``"wang2011"`` (LFP, C-rate form).
    alpha_c, beta_c, gamma_c, b_exponent, c_exponent, soc_0 : float
        Severity function Y_c = α + β·r^b + γ·(SOC_min − SOC_0)^c.
    activation_energy_J_per_mol : float
        E_a (22406 J/mol).
    throughput_exponent : float
        ξ = z (0.48).
    reference_cell_capacity_Ah : float
        Capacity of the cell the model was fitted on (15 Ah, UNCONFIRMED); pack throughput is
        scaled by this over the pack capacity so the number of equivalent full cycles is kept.
    soc_min_clamp : float
        SOC_min from the trace is clamped to at least this (0.25: the fit's SOC_0).
    ratio_r : float
        Charge-depleting ratio r; a BEV is always charge depleting (1.0).
    """

    model: str = "cordoba2015"
    alpha_c: float = 137.0
    beta_c: float = 420.0
    gamma_c: float = 9610.0
    b_exponent: float = 0.34
    c_exponent: float = 3.0
    soc_0: float = 0.25
    activation_energy_J_per_mol: float = 22406.0
    throughput_exponent: float = 0.48
    reference_cell_capacity_Ah: float = 15.0
    soc_min_clamp: float = 0.25
    ratio_r: float = 1.0

    def __post_init__(self) -> None:
        check_choice(self, "model", AGING_MODELS)
        check_nonnegative(self, "alpha_c", "beta_c", "gamma_c", "b_exponent", "c_exponent")
        check_positive(self, "activation_energy_J_per_mol", "reference_cell_capacity_Ah")
        check_range(self, "throughput_exponent", 0.0, 1.5, lo_open=True)
        check_range(self, "soc_0", 0.0, 1.0)
        check_range(self, "soc_min_clamp", 0.0, 1.0)
        check_range(self, "ratio_r", 0.0, 1.0)
