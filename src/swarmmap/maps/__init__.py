"""Chapters 4-6: from a PoseLog to an evidence grid, its barcode, obstacles, roadmap, routes and metric map."""
