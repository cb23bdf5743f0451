"""The Textual viewer: the app, its view of the frame, the side panel and its widgets, styled
in `.tcss`. A face: it may import every layer below (the CLI starts it through
`termphong.tui.run.run_viewer`, lazily); nothing below imports it.
"""
