"""flyaq.geometry: the FLYAQ auxiliary functions Divide, Appr and Cover (paper section 3.4) as pure functions.

Modules: ``frames`` (local metric frame), ``types`` (obstacles, zones, enlargement), ``registry`` (pluggable
algorithms), ``divide``, ``appr`` (+ ``deconflict``), ``cover``; helpers ``visibility`` and ``minwidth``.
"""
