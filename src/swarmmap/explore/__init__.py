"""Chapter 7: lidar robots exploring on Lévy walks (plain, information-driven, frontier) and mapping by consensus."""
