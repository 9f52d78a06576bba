"""Stage 4, emitting C: the scheduled programs printed through the Jinja2 templates of templates/, beside
the fixed C of templates/runtime/.

Importing this package imports nothing (`runtime`, no sympy, is read when a module is loaded).
"""
