"""Push-recovery reflex for a standing point-foot biped using hip torque only."""
