"""clik_pin: closed-loop inverse kinematics on Pinocchio (screw branch stub).

The main tree owns the real package ``__init__``; this branch only adds
:mod:`clik_pin.screw` and :mod:`clik_pin.exceptions`.
"""
