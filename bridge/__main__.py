"""`python -m bridge`: the same as the `lucy-bridge` command."""

from bridge.cli import main

raise SystemExit(main())
