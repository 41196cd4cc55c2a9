"""Paths with guaranteed clearance (§V): constrained Delaunay triangulation, A* with a disc test, funnel."""
