"""The Textual viewer: the app and its jobs (keys, shaders, export, status, lifecycle, warm-up),
its live view (`view/`), the side panel and its widgets, styled in `.tcss`. A face: it may
import every layer below (the CLI starts it through `termphong.tui.run.run_viewer`, lazily,
and it uses the CLI's argument checks); nothing below imports it.
"""
