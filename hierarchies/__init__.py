"""The shipped hierarchies, city maps, car presets and Follow weights, installed as package data.

``hrlkit.SHIPPED`` is this folder (in a checkout: ``hierarchies/``; installed: inside the package), and
``hrlkit run NAME`` finds ``NAME.yaml`` here when NAME is no file.
"""
