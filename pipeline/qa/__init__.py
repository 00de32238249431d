"""Quality checks of the code: the regression against golden metrics, the stage benchmarks and the
stage memory measurements."""
