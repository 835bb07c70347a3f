"""Decks: the variables table a template sees, computed from a scene (LIGGGHTS's own in
liggghts_context), and the sandboxed Jinja rendering of the bed, sink and collide decks.
"""
