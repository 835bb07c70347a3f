"""LIGGGHTS-PUBLIC 3.8 (Debian's binary): `gran model hertz tangential history`.
backend.py is its entry in the registry; contact.py its law, context.py its deck variables."""
