"""Model tables from numpy arrays, python-control StateSpace objects and (A, B) lists."""
import numpy as np


def matrix(x, name):
    """A 2-D list of floats from an array-like (a 1-D input of length n is a column)."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a.reshape(-1, 1)
    if a.ndim != 2:
        raise ValueError(f"{name}: expected a matrix, got an array of {a.ndim} dimensions")
    return a.tolist()


def vector(x):
    return None if x is None else np.atleast_1d(np.asarray(x, dtype=float)).tolist()


def from_statespace(sys):
    """(A, B, dt) of a python-control StateSpace (dt = 0 or None for continuous time)."""
    a = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)
    dt = getattr(sys, "dt", None)
    if dt is True:
        raise ValueError("a discrete StateSpace needs a numeric sampling time dt, not True")
    return a, b, (float(dt) if dt else None)


def vertex_tables(vertices, continuous):
    keys = ("a", "b") if continuous else ("phi", "g")
    out = []
    for j, v in enumerate(vertices):
        x, y = v
        out.append({keys[0]: matrix(x, f"vertex[{j}].{keys[0]}"),
                    keys[1]: matrix(y, f"vertex[{j}].{keys[1]}")})
    return out


def signal_tables(items, what):
    """[[state]] / [[input]] entries from names or (name, unit) pairs or dicts."""
    if items is None:
        return None
    out = []
    for s in items:
        if isinstance(s, dict):
            out.append(dict(s))
        elif isinstance(s, (tuple, list)):
            name, unit = s
            out.append({"name": name, "unit": unit})
        else:
            out.append({"name": str(s)})
    return out
