"""The studies layer: the seed paper's study (:mod:`.paper`, its report :mod:`.report`), and the sensing, embedded,
switching, bandwidth and serial-arm studies (:mod:`.sensing`, :mod:`.embedded`, :mod:`.switching`,
:mod:`.bandwidth`, :mod:`.arm`), the golden vectors (:mod:`.vectors`). With :mod:`flexjoint.config.presets`, the
only place that knows the paper's cases. Every study returns a :class:`._common.StudyResult` and checks its
arguments with :mod:`._common`."""
