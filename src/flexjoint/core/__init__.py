"""The core layer: the only user of cffi. Loads the compiled C core and its headers (:mod:`._core`), maps the
config layer's names to the C enums (:mod:`.enums`) and marshals a validated scenario into the C structs
(:mod:`.build`)."""
