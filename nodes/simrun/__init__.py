"""The ``agv-sim`` application: trial sweeps of the headless engine, recorded into bags.

Sits above the simulator core (``nodes.sim``) and the bag writer (``nodes.bags``).
"""
