"""``python -m hoprs``: the command line."""

from .cli import main

raise SystemExit(main())
