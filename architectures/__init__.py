"""Bundled architecture files: each is a Python file building `architecture = Architecture(...)`.

Load one by name: `ivdesign gen active_wrist`, or `generator.load_architecture("active_wrist")`.
"""
