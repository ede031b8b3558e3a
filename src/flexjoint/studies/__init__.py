"""The studies layer: the seed paper's study (:mod:`.study`, its report :mod:`.report`) and the sensing study
(:mod:`.sensing`). With :mod:`flexjoint.config.presets`, the only place that knows the paper's cases."""
