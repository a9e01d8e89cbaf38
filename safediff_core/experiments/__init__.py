"""The paper's experiments on top of training and evaluation: the method table, evaluation runs,
Table 1 (benchmark), Table 2 (real-proxy), DAgger, the paper's own tables and the results report."""
