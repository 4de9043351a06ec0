"""``python -m blade_rig_sim``: the ``blade-rig`` command line."""

import sys

from blade_rig_sim.tools.cli import main

sys.exit(main())
