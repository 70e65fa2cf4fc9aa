"""Policies that drive ``ev_srm_env``: the paper's baseline controllers and the SB3 glue.

Empty for now: the package exists so that the project installs both of its import packages.
"""
