"""The PD attitude controller node, installed as ``spacecraft_sim_controller``."""
