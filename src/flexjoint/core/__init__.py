"""The core layer: the only code that touches cffi objects. Loads the compiled C core and its headers
(:mod:`._core`), maps the config layer's names to the C enums (:mod:`.enums`), marshals a validated scenario into
the C structs and runs it (:mod:`.build`), reads what a run produced into plain numpy data (:mod:`.records`), and
evaluates the plant's equations (:mod:`.plant`) and an arm's rigid-body dynamics (:mod:`.dynamics`) for the layers
above; the scenario's ``fj_model`` as plain bytes with the layout facts an FMU needs (:mod:`.image`, for
:mod:`flexjoint.export`)."""
