"""The phase-based winch controller (thesis Chapter 10 and Chapter 6), plain Python: no rclpy.

Small parts, each one law: launch_profile (Figure 10.3), deploy_law (Figure 10.8), retrieve_law
(10.3.3), stop_ramp (Figure 10.12), relay (Chapter 6), adaptive, limits, cycles; phases composes
them into the PhaseMachine the controller node and the batch runner drive.
"""
