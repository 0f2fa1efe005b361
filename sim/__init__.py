"""Boats, sails, appendages, the VPP and the time-domain simulator.

Not built yet: see the open issues for the VPP and the simulator.
"""
