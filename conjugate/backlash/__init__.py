"""The no-load backlash: the gap between FS teeth (posed by the precise kinematics) and the CS tooth
spaces, over the whole WG cycle (the backlash stage) or over the engagement sector (the optimiser)."""
