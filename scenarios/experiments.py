"""The co-simulations of thesis section 5.6 (Figures 5.5-5.18), as data.

Fourteen runs: four schemes (pure position control and the three force controllers of
5.5) times the force-reference/disturbance variants of 5.6. Each run is one SSD file
``<scheme>_<variant>.ssd`` of the package ``cooperative.ssp``; this module is the single
place that says which components each run has, how they are wired and which parameter
sets (``.ssv`` files) they bind. :mod:`scenarios.sspfiles` writes the XML from it.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Schemes of 5.5/5.6 and the controller FMU (model name) each uses; None = no controller.
SCHEMES: dict[str, str | None] = {
    "position": None,
    "direct_force": "DirectForce",
    "impedance": "Impedance",
    "admittance": "Admittance",
}

#: Variants of 5.6: (force reference set, disturbance set).
VARIANTS: dict[str, tuple[str, str]] = {
    "fref0": ("fref_zero", "dist_none"),
    "fref0_pulse": ("fref_zero", "dist_pulse"),
    "fref_const": ("fref_const", "dist_none"),
    "fref_const_pulse": ("fref_const", "dist_pulse"),
    "fref_varying": ("fref_varying", "dist_none"),
}

#: Which variants each scheme is run with in the thesis (Figures 5.5-5.18).
RUNS: dict[str, tuple[str, ...]] = {
    "position": ("fref0", "fref0_pulse"),  # Fig. 5.5, 5.9
    "direct_force": tuple(VARIANTS),  # Fig. 5.6, 5.10, 5.13, 5.15, 5.17
    "impedance": ("fref0", "fref0_pulse"),  # Fig. 5.7, 5.11
    "admittance": tuple(VARIANTS),  # Fig. 5.8, 5.12, 5.14, 5.16, 5.18
}

#: The thesis figure behind each run.
FIGURES: dict[str, str] = {
    "position_fref0": "5.5",
    "direct_force_fref0": "5.6",
    "impedance_fref0": "5.7",
    "admittance_fref0": "5.8",
    "position_fref0_pulse": "5.9",
    "direct_force_fref0_pulse": "5.10",
    "impedance_fref0_pulse": "5.11",
    "admittance_fref0_pulse": "5.12",
    "direct_force_fref_const": "5.13",
    "admittance_fref_const": "5.14",
    "direct_force_fref_const_pulse": "5.15",
    "admittance_fref_const_pulse": "5.16",
    "direct_force_fref_varying": "5.17",
    "admittance_fref_varying": "5.18",
}

#: The default experiment (``SystemStructure.ssd`` and ``make demo``): admittance control
#: with F_ref = 0 and the 10 N disturbance pulse (Fig. 5.12), the run that shows the most
#: of the study at once (force feedback, the disturbance and its removal).
DEFAULT_EXPERIMENT = "admittance_fref0_pulse"

#: Communication step of every run, s. The trajectory table is sampled at 5 ms (thesis
#: path2traj); 1 ms keeps the Jacobi delay of the force loop small against the joint time
#: constants (30 ms) and is the step of the speed target of the experiments issue.
STEP_SIZE = 1e-3
#: Stop time, s. The default trajectory moves for 4.2 s and then holds its final pose; the
#: runs go on to 8 s so that the slowest loop (direct force in translation, time constant
#: about 3 Ti / 2 = 0.45 s with the thesis gains on the 4 N/mm beam) reaches its steady
#: state before the steady-state errors are measured over the last 0.5 s.
STOP_TIME = 8.0

#: Where each component runs with two processes (``--jobs 2``; 0 the master, 1 the worker):
#: the controller with its sources (trajectory, disturbance, fref) in the worker, the plants
#: and the contact with the master, which also does the orchestrator's own work. Chosen by
#: wall time, not by ``--timing``'s balance of per-call figures: the whole default run in
#: memory (``run(..., jobs=2, placement=...)``), best of 5, alternated with the others, took
#: 0.78 s, against 0.84-0.85 s with fref or the disturbance in the master, 0.87 s with the
#: trajectory there and 0.95-0.96 s with a plant in the worker.
PLACEMENT_TWO_PROCESSES = {"trajectory": 1, "irb6": 0, "irb2000": 0, "contact": 0,
                           "disturbance": 1, "controller": 1, "fref": 1}
#: The same for position control (no controller, no F_ref source): 64 us in the worker
#: against 74 in the master.
PLACEMENT_TWO_PROCESSES_POSITION = {"trajectory": 1, "irb6": 0, "irb2000": 0, "contact": 1,
                                    "disturbance": 0}


def placement(jobs: int, scheme: str = "admittance") -> dict[str, int] | None:
    """The placement of a scheme's components for ``jobs`` processes: the balanced one for
    two, else None (the orchestrator deals them out in SSD order)."""
    if jobs != 2:
        return None
    return dict(PLACEMENT_TWO_PROCESSES if SCHEMES[scheme] else
                PLACEMENT_TWO_PROCESSES_POSITION)


#: The force reference of 5.6, "(1 2 3) N for the forces and (200 100 50) Nmm for the torques".
FREF_CONST = (1.0, 2.0, 3.0, 0.2, 0.1, 0.05)
#: The disturbance of 5.6: "a force of 10N is added to the contact force in the z-axis at
#: 2.5 s for a duration of 0.05s".
PULSE = {"channel": 3, "start": 2.5, "duration": 0.05, "amplitude": 10.0}
#: The varying force reference (the thesis does not give its shape): every channel follows
#: FREF_CONST scaled by this piecewise-linear profile (time s, scale): zero, a step up to
#: the constant reference at 1 s, a ramp down to minus half of it between 2.5 s and 3.5 s, and
#: back to zero at 4.5 s. Steps test the response time, the ramp the tracking.
FREF_VARYING_PROFILE = ((0.0, 0.0), (1.0, 0.0), (1.001, 1.0), (2.5, 1.0), (3.5, -0.5),
                        (4.5, -0.5), (4.501, 0.0), (8.0, 0.0))


@dataclass(frozen=True)
class Experiment:
    """One run: ``name = f"{scheme}_{variant}"``."""

    scheme: str
    variant: str

    @property
    def name(self) -> str:
        return f"{self.scheme}_{self.variant}"

    @property
    def controller(self) -> str | None:
        return SCHEMES[self.scheme]

    @property
    def fref_set(self) -> str:
        return VARIANTS[self.variant][0]

    @property
    def disturbance_set(self) -> str:
        return VARIANTS[self.variant][1]

    @property
    def figure(self) -> str:
        return FIGURES[self.name]

    @property
    def ssd(self) -> str:
        return f"{self.name}.ssd"

    @property
    def pulse(self) -> bool:
        """Whether the run has the 10 N disturbance pulse (:data:`PULSE`)."""
        return self.disturbance_set == "dist_pulse"

    @property
    def title(self) -> str:
        """Plain words: ``Admittance control, F_ref = 0, 10 N pulse on Fz at 2.5 s``."""
        scheme = {"position": "Position control (no force feedback)",
                  "direct_force": "Direct force control", "impedance": "Impedance control",
                  "admittance": "Admittance control"}[self.scheme]
        fref = {"fref_zero": "F_ref = 0",
                "fref_const": "F_ref = (1, 2, 3) N, (0.2, 0.1, 0.05) N.m",
                "fref_varying": "varying F_ref"}[self.fref_set]
        parts = [scheme] + ([] if self.scheme == "position" else [fref])
        if self.pulse:
            parts.append(f"{PULSE['amplitude']:g} N pulse on Fz at {PULSE['start']:g} s")
        return ", ".join(parts) + f" (thesis Fig. {self.figure})"


def all_experiments() -> list[Experiment]:
    """The 14 runs of Figures 5.5-5.18, in the order of :data:`FIGURES`."""
    runs = [Experiment(s, v) for s, variants in RUNS.items() for v in variants]
    order = list(FIGURES)
    return sorted(runs, key=lambda e: order.index(e.name))


def experiment(name: str) -> Experiment:
    """The experiment called ``name`` (``<scheme>_<variant>``, with or without ``.ssd``)."""
    key = name.removesuffix(".ssd")
    for e in all_experiments():
        if e.name == key:
            return e
    known = ", ".join(e.name for e in all_experiments())
    raise KeyError(f"unknown experiment {name!r}; known: {known}")
