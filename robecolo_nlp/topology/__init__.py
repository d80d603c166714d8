"""Problem 2: the reliable topology of the proximal links (FE models, design, targets, NLP, continuation, sweep, part)."""
