"""The engine every result runs through: what one evaluation run is (:mod:`.config`), the planner each
method evaluates with (:mod:`.planners`), and running it on a scenario set (:mod:`.evaluate`).

The studies (``safediff_core.studies``) are built on it; it knows none of them. Importing this package
loads neither the simulator nor torch (``evaluate`` does, when imported)."""
