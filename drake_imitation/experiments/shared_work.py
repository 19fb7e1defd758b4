"""Work that the `simulate` runs of one process share when their
scenarios' definitions make it the same work (`experiments` runs
scenarios that differ only in their reproduction).

- The demonstrations (and their replay page) of scenarios that
  demonstrate alike: every field that recording reads is the same. The
  fields that only the learning, the reproduction and its measure read
  are left out of the comparison (`demonstration_key`), and so is the
  plant's time step where no demonstration is simulated (the kinematic
  person's ground truth: the recording poses the plant, never steps it).
- The reproduction of a scenario whose twin, with its obstacles removed,
  another scenario reproduces again (Fig. 7's obstacle-free run): the same
  scenario learned from the same demonstrations (`reproduction_key`)
  gives the same motion.

Each key is the scenario's typed YAML (`yaml_dump_typed`), so two
scenarios share only where every compared field is equal. What is shared
is what a recomputation gives, array for array (the replay page only
differs in the Meshcat objects' random ids).
"""

import dataclasses
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed

from drake_imitation.station.scenario import (
    BoardConfig,
    LearningConfig,
    ReproductionConfig,
    SuccessConfig,
)


def demonstration_key(scenario):
    """What the demonstrations of `scenario` depend on, as text: the
    scenario without its source, learning, reproduction, success
    criteria and reproduced board, and without its time step when the
    kinematic person's ground truth is recorded; None where the
    demonstrations are not shared (marker or video capture)."""
    config = scenario.demonstration
    if config.capture != "ground_truth":
        return None
    kept = dataclasses.replace(
        scenario,
        source_path="",
        learning=LearningConfig(),
        reproduction=ReproductionConfig(),
        success=SuccessConfig(),
        whiteboard=dataclasses.replace(
            scenario.whiteboard, reproduced=BoardConfig()
        ),
    )
    if config.person == "kinematic":
        kept = dataclasses.replace(kept, time_step=0.0)
    return yaml_dump_typed(kept)


def reproduction_key(scenario):
    """What an incremental reproduction of `scenario`, learned from its
    own demonstrations, depends on: the whole scenario but its source."""
    return yaml_dump_typed(dataclasses.replace(scenario, source_path=""))


class SharedWork:
    """The shared work of one process's `simulate` runs (module doc).

    Attributes:
        recorded: `demonstration_key` -> (demonstrations, the bytes of
            their `replay_demos.html`).
        reproduced: `reproduction_key` -> the reproduction's log (a
            `Demonstration`).
        reused: One line per piece of work reused (which scenario took
            what from which, by their files' stems), for the report.
    """

    def __init__(self):
        self.recorded = {}
        self.reproduced = {}
        self.reused = []
        self._sources = {}

    def demonstrations(self, scenario):
        """(demonstrations, replay page bytes) recorded for a scenario
        that demonstrates as `scenario` does, or None."""
        key = demonstration_key(scenario)
        found = self.recorded.get(key) if key is not None else None
        if found is not None:
            self._note("demonstrations", key, scenario)
        return found

    def keep_demonstrations(self, scenario, demos, replay_page):
        key = demonstration_key(scenario)
        if key is not None:
            self.recorded[key] = (list(demos), bytes(replay_page))
            self._sources[("demonstrations", key)] = scenario.source_path

    def reproduction(self, scenario):
        """The log of an incremental reproduction of `scenario` run
        before, or None."""
        key = reproduction_key(scenario)
        found = self.reproduced.get(key)
        if found is not None:
            self._note("reproduction", key, scenario)
        return found

    def keep_reproduction(self, scenario, log):
        key = reproduction_key(scenario)
        self.reproduced[key] = log
        self._sources[("reproduction", key)] = scenario.source_path

    def _note(self, what, key, scenario):
        source = self._sources.get((what, key), "")
        self.reused.append(
            f"{_name(scenario.source_path)}: {what} of {_name(source)}"
        )


def _name(source_path):
    """A scenario's name in the report: its file's stem."""
    return Path(source_path).stem if source_path else "a scenario"
