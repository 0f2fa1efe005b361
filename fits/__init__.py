"""Reduction, scaling and the effects model (water, friction lines, Prohaska, fits).

Not built yet: see the open issues for the reduction and the effects model.
"""
