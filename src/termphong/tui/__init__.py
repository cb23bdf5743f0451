"""The Textual viewer. Import `termphong.tui.run.run_viewer` (the CLI does, lazily)."""
