"""Checks of the engines and the decks: the binary-collision check, the regression against
tests/reference, and the golden decks of every preset.
"""
