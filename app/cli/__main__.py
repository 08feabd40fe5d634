"""``python -m app.cli``: the ``uav-aco`` command."""

import sys

from app.cli.main import main

sys.exit(main())
