"""The FS tooth's motion: its pose (β, p) in the CS frame S2 as a function of one angle, in both
methods (precise: x = φ1; approximate: x = φ), with derivatives; the tabulated neutral ellipse of
the fast paths; tooth placement over the WG cycle."""
