"""The spacecraft model: NCF hub and rigid panels, ANCF beams, joint angles, springs and
cable loop, latches, clearance-joint contact, and the assembled equations of motion."""
