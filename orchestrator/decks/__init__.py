"""Decks: the variables table a template sees, formatted from a target's Derived numbers (LIGGGHTS's
own in liggghts_context), and the sandboxed Jinja rendering of the bed, sink and collide decks.
"""
