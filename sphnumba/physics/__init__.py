"""Physics formulas written once for both backends (imports only math, numpy dtypes, _jit)."""
