"""Problem 1: the link lengths and the camera pose (constraints C1-C5, the NLP, the judge, results)."""
