"""``python -m lincam``: the ``lincam`` command."""

import sys

from lincam.command import main

sys.exit(main())
