# One standalone tag36h11 tag on top of each object, its id the one the bridge's [objects]
# gives the object (bridges/config/fetch-ros.toml). size: the black square's side in metres,
# as printed (measure it: the detector's range estimate scales with it).
standalone_tags:
  [
    {id: 0, size: 0.04, name: tag_o0},
    {id: 1, size: 0.04, name: tag_o1},
    {id: 2, size: 0.04, name: tag_o2},
    {id: 3, size: 0.04, name: tag_o3},
  ]
tag_bundles:
  [
  ]
