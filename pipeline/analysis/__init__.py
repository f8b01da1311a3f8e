"""Analysis of returns: episodes, discounted returns, evaluation on common seeds, statistics."""
