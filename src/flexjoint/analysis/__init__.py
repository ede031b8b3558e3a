"""The analysis layer: metrics of a run (:mod:`.metrics`) and figures (:mod:`.plotting`). General: nothing here
simulates, and nothing knows the seed paper's study beyond the case labels of :mod:`flexjoint.config.presets`."""
