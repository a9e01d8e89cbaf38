"""What is run and how it is scored: the profiles (scales), the split table, the scenario sets and the
paper's metrics. Light to import: nothing here loads the simulator or torch."""
