"""``python -m flexjoint.cli``: the same as the ``flexjoint`` command."""

import sys

from . import main

sys.exit(main())
