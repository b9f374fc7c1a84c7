"""Matplotlib for every figure: the Agg backend (no display), imported only when drawing."""


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
