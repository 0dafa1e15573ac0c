"""The thesis' micromechanical criteria (Chapter 2) as RVE diagnostics, computed on request.

    knobs.py       DiagnosticKnobs: the criteria's named knobs
    micro.py       per-contact micromechanics: contact frames, p and tau from contacts, force sums,
                   CCB kinematics (Eq. 2.10-2.12), contact mechanisms
    registry.py    register(name, outputs, needs=, dims=): the registry every name lives in
    measures.py    the built-in diagnostics, one registered function each
    evaluation.py  Evaluation: what one tracker call may read, computed on first access
    tracker.py     DiagnosticsTracker: requested names across increments, checkpoints
    criteria.py    time series: peak, critical-state onset, rates, dilation, test summary
    dilatancy.py   stress-dilatancy relations (Table 2.1)
    csl.py         critical state line pressures and fit
    velocity.py    fluctuating velocity field (Fig. 2.15)
    studies.py     drivers: a drained test along a loading path, CSL sweeps, parallel_map, save_run
    plots.py       plots (matplotlib imported only when plotting)
    ccb.py         closed-connected boundaries (Eq. 2.6-2.8)

The names, their outputs, thesis equations and conventions are in docs/diagnostics.md.
"""

from . import ccb
from .criteria import (
    detect_critical_state,
    detect_peak,
    dilation_series,
    moving_average,
    rates,
    summarize_test,
)
from .csl import CSL_PRESSURES_KPA, csl_pressures, fit_csl
from .dilatancy import STRESS_DILATANCY_MODELS, THESIS_TABLE_2_1, stress_dilatancy, stress_dilatancy_table
from .evaluation import Evaluation
from .knobs import DiagnosticKnobs
from .micro import (
    ccb_kinematics,
    classify_mechanisms,
    contact_frame,
    contact_p_tau,
    dilation_angle_of,
    force_sums,
    principal_2d,
    wall_pseudo_contacts,
)
from .plots import plot_ccb, plot_csl, plot_drained, plot_fluctuating_velocity, plot_series
from .registry import Diagnostic, names, outputs_of, register
from .studies import (
    CHAPTER2_CCB_NAMES,
    CHAPTER2_NAMES,
    THESIS_ASPECT,
    chapter2_sample,
    cost_note,
    critical_state_line,
    format_mean_std,
    parallel_map,
    printed_by,
    run_biaxial,
    run_stage,
    run_triaxial,
    save_run,
    seed_stats,
    seeds_note,
    write_doc_block,
)
from .tracker import STATE_VERSION, DiagnosticsTracker
from .velocity import fluctuating_velocity

#: the built-in names (``names()`` also lists any registered since)
NAMES: tuple[str, ...] = names()

__all__ = [
    "NAMES",
    "STATE_VERSION",
    "CHAPTER2_NAMES",
    "CHAPTER2_CCB_NAMES",
    "CSL_PRESSURES_KPA",
    "STRESS_DILATANCY_MODELS",
    "THESIS_TABLE_2_1",
    "Diagnostic",
    "DiagnosticKnobs",
    "DiagnosticsTracker",
    "Evaluation",
    "ccb",
    "ccb_kinematics",
    "classify_mechanisms",
    "contact_frame",
    "contact_p_tau",
    "critical_state_line",
    "csl_pressures",
    "detect_critical_state",
    "detect_peak",
    "dilation_angle_of",
    "dilation_series",
    "fit_csl",
    "fluctuating_velocity",
    "force_sums",
    "moving_average",
    "names",
    "outputs_of",
    "parallel_map",
    "plot_ccb",
    "plot_csl",
    "plot_drained",
    "plot_fluctuating_velocity",
    "plot_series",
    "principal_2d",
    "rates",
    "register",
    "run_biaxial",
    "chapter2_sample",
    "run_triaxial",
    "run_stage",
    "save_run",
    "seed_stats",
    "format_mean_std",
    "THESIS_ASPECT",
    "seeds_note",
    "cost_note",
    "printed_by",
    "write_doc_block",
    "stress_dilatancy",
    "stress_dilatancy_table",
    "summarize_test",
    "wall_pseudo_contacts",
]
