"""Morton keys and the linear octree shared by neighbour search and gravity."""
from parsph.tree.morton import morton_keys, sort_order
from parsph.tree.octree import Tree, build_tree

__all__ = ["morton_keys", "sort_order", "Tree", "build_tree"]
