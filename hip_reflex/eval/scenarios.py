"""
The demo's scenarios and controllers as data, ROS-free.

Scenarios are the paper's section 5 pushes, applied as the state right after
the push (the bridge's reset perturbation).  A controller is a set of
``reflex_node`` parameters; since the parameters that select a controller
change as the reflex grows, each controller lists *variants* tried in order:
a variant applies if the running node declares every one of its parameters
with the requested value and none of its ``absent`` parameters (so an older
node without a ``controller`` parameter runs the LQR alone as
``enabled: false``, and a newer one with it is never run mislabelled).
New controllers and scenarios are new rows here.
"""

from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple

from hip_reflex.errors import InvalidInput
from hip_reflex.eval.episode import Push


class ScenarioError(InvalidInput):
    """Unknown scenario or controller name (the message lists the known ones)."""


@dataclass(frozen=True)
class Scenario:
    """
    One push experiment.

    Attributes
    ----------
    key : str
        Short name.
    title : str
        What it is, for the report.
    push : Push
        The disturbance.
    snapshot_interval : float
        Time between snapshot frames [s] (paper: 0.08 s Figs. 7, 11; 0.05 s Fig. 9).

    """

    key: str
    title: str
    push: Push
    snapshot_interval: float = 0.08


@dataclass(frozen=True)
class Variant:
    """Parameters that select a controller in one version of ``reflex_node``."""

    parameters: Mapping[str, object]
    absent: Tuple[str, ...] = ()


@dataclass(frozen=True)
class Controller:
    """
    A controller of the comparison.

    Attributes
    ----------
    key, label : str
        Short name and description.
    variants : tuple of Variant
        Tried in order (see the module docstring).
    scenarios : tuple of str or None
        The scenarios it runs on (None: all).

    """

    key: str
    label: str
    variants: Tuple[Variant, ...]
    scenarios: Optional[Tuple[str, ...]] = None


SCENARIOS: Dict[str, Scenario] = {s.key: s for s in (
    Scenario('STB', 'force through the CoM (Fig. 7, 8)', Push(dx=0.005, dx_dot=0.2), 0.08),
    Scenario('ATB', 'torque about the CoM: trunk pitch (Figs. 9, 10)', Push(pitch=0.75), 0.05),
    Scenario('UTB', 'force and torque (Figs. 11-13)',
             Push(dx=0.005, dx_dot=0.2, dtheta_dot=0.5), 0.08),
)}

CONTROLLERS: Dict[str, Controller] = {c.key: c for c in (
    Controller('closed_loop', 'closed-loop reflex (tracked primitive + LQR)',
               (Variant({'controller': 'closed_loop'}),)),
    Controller('primitive_lqr', "paper's open-loop primitive + LQR",
               (Variant({'controller': 'open_loop'}),
                Variant({'enabled': True}, absent=('controller',)))),
    Controller('lqr', 'tuned LQR alone',
               (Variant({'controller': 'lqr'}),
                Variant({'enabled': False}, absent=('controller',)))),
    Controller('pratt', 'Pratt single bang + LQR', (Variant({'controller': 'pratt'}),),
               scenarios=('STB',)),
)}


@dataclass(frozen=True)
class Run:
    """One (scenario, controller) pair of the demo."""

    scenario: Scenario
    controller: Controller


def plan_runs(scenarios=None, controllers=None, push: Optional[Push] = None):
    """
    Return the list of :class:`Run` in demo order.

    Parameters
    ----------
    scenarios, controllers : sequence of str, optional
        Keys to run (default all); a controller limited to some scenarios
        runs only on those.
    push : Push, optional
        A custom push: replaces the scenarios by one scenario 'custom'.

    Raises
    ------
    ScenarioError
        For an unknown key.

    """
    if push is not None:
        chosen = [Scenario('custom', 'custom push', push)]
    else:
        keys = list(SCENARIOS) if not scenarios else list(scenarios)
        for key in keys:
            if key not in SCENARIOS:
                raise ScenarioError(f'unknown scenario {key!r}; known: {list(SCENARIOS)}')
        chosen = [SCENARIOS[k] for k in keys]
    ckeys = list(CONTROLLERS) if not controllers else list(controllers)
    for key in ckeys:
        if key not in CONTROLLERS:
            raise ScenarioError(f'unknown controller {key!r}; known: {list(CONTROLLERS)}')
    runs = []
    for scenario in chosen:
        for key in ckeys:
            ctrl = CONTROLLERS[key]
            limited = ctrl.scenarios is not None and scenario.key != 'custom'
            if limited and scenario.key not in ctrl.scenarios and controllers is None:
                continue
            runs.append(Run(scenario, ctrl))
    return runs
