"""A copy of a JSON-like document with one field deleted or replaced (result readers'
tests): ``mutated(data, ("verification", "satisfied"), "yes")``."""
import copy

#: ``value`` that deletes the field instead of replacing it
DELETE = KeyError


def mutated(data, path, value=DELETE):
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out
