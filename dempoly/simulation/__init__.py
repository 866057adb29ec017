"""The simulation: `Simulation`, a small public facade over parts with one job each (docs/design.md §8).

- `dempoly.simulation.facade`: `Simulation` itself — the state, the order of work, the public methods;
- `dempoly.simulation.settings`: `Settings`, the settings checked by name when given;
- `dempoly.simulation.dynamics`: `Dynamics`, the model, engine, neighbour list and packing of the bodies,
  and the stages of one force evaluation (broad phase, narrow phase, checks, contact law, accelerations);
- `dempoly.simulation.guards`: the blow-up checks of the contacts and of the state, and the dt advice;
- `dempoly.simulation.observers`: observers and the progress bar of a run;
- `dempoly.formats.statefile`: `save` and `load` of the versioned state file;
- `dempoly.simulation.stops`: `SourceClear`, a condition that ends a run early (a pour's source test);
- `dempoly.engines.compiled_path`: the marshalling in and out of the compiled engine's run of steps.

A step of the Gear integrator is *predict → broad phase → narrow phase → contact law → correct*; the
integrator owns predict and correct and calls the force function of `Dynamics.force_function` once.
After the step: non-finite values, speeds and energy growth are checked, observers are called.
"""

from dempoly.formats.statefile import SAVED
from dempoly.simulation.facade import Simulation
from dempoly.simulation.guards import INITIAL_OVERLAP_WARNING
from dempoly.simulation.observers import Observer
from dempoly.simulation.stops import SourceClear

__all__ = ["INITIAL_OVERLAP_WARNING", "SAVED", "Observer", "Simulation", "SourceClear"]
