<launch>
  <!-- apriltag_ros on the Fetch's head camera, with this directory's settings and tags:
       detections on /tag_detections (apriltag_ros/AprilTagDetectionArray), one per image,
       stamped at capture, in head_camera_rgb_optical_frame. -->
  <arg name="config_dir" default="$(dirname)" />
  <node pkg="apriltag_ros" type="apriltag_ros_continuous_node" name="apriltag_ros_continuous_node"
        clear_params="true" output="screen">
    <remap from="image_rect" to="/head_camera/rgb/image_rect_color" />
    <remap from="camera_info" to="/head_camera/rgb/camera_info" />
    <param name="publish_tag_detections_image" type="bool" value="false" />
    <param name="queue_size" type="int" value="1" />
    <rosparam command="load" file="$(arg config_dir)/settings.yaml" />
    <rosparam command="load" file="$(arg config_dir)/tags.yaml" />
  </node>
</launch>
