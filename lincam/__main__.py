"""``python -m lincam``: the ``lincam`` command."""

import sys

from renderer.cli import main

sys.exit(main())
