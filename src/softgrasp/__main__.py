"""``python -m softgrasp`` runs the command line."""

from softgrasp.cli import main

raise SystemExit(main())
