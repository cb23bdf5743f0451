"""`python -m termphong` is the `termphong` command."""

from termphong.cli import main

raise SystemExit(main())
