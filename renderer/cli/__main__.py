"""``python -m renderer.cli``: the ``lincam`` command."""

import sys

from . import main

sys.exit(main())
