"""The CS flank fitted by arcs (concave, line, convex) to the conjugate points, clear of the FS
tooth's keep-out paths, and the CS tooth space built from the fit (fillets, tip)."""
