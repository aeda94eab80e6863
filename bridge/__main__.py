"""`python -m lucy_live.bridge`: the same as the `lucy-bridge` command."""

from .cli import main

raise SystemExit(main())
