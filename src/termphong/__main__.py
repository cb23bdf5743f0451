"""`python -m termphong` is the `termphong` command."""

from termphong.cli.main import main

raise SystemExit(main())
