"""Reading stage results back: a design's metrics, the approximate-vs-precise comparison, the paper's
claims, the end-of-run summary, the tooth figure, A/B tables."""
