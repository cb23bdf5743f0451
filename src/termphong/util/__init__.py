"""Utilities with no knowledge of 3D: text escaping, limits, caches, signals, the thread pool,
atomic files, the plugin registry. The bottom layer: it imports nothing else of termphong, so
any layer may use it.
"""
