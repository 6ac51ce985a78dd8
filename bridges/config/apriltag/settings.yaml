# apriltag_ros (3.2, Noetic) continuous detector settings for the Fetch's head camera.
# Load with the node: rosparam load settings.yaml /apriltag_ros_continuous_node (or through
# fetch-apriltag.launch beside this file). Keys and defaults are apriltag_ros's own
# (config/settings.yaml there); the values differing from its defaults say why.
tag_family:        'tag36h11'  # the family the object tags are printed from
tag_threads:       2
tag_decimate:      1.0         # full VGA: 4 cm tags at 1.5 m are about 17 px wide
tag_blur:          0.0
tag_refine_edges:  1
tag_debug:         0
max_hamming_dist:  2
# Each detection's frame under head_camera_rgb_optical_frame, named by tags.yaml; the bridge
# reads the detection arrays (tag_detections), the frames are for RViz.
publish_tf:        true
transport_hint:    "raw"
