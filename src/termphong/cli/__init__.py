"""The `termphong` command: `args` its grammar, `main` its commands. A face: it may import
every layer and the other faces, and is imported by none but `termphong.__main__`.
"""
