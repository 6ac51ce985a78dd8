<?xml version="1.0"?>
<!-- A Fetch-class mobile manipulator for tabletop rearrangement: our own description with
     primitive shapes only (no meshes). Joint names, origins, axes and limits follow the
     published Fetch description (see ../shared/reference/fetch-robot.md); shapes and masses
     are coarse stand-ins sized to the real links. Units: metres, radians, kilograms. -->
<robot name="fetch_class">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <mass value="70.0"/>
      <inertia ixx="0.7000" ixy="0" ixz="0" iyy="0.7000" iyz="0" izz="0.7000"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3" length="0.36"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.18" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3" length="0.36"/></geometry>
    </collision>
  </link>
  <link name="l_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.3"/>
      <inertia ixx="0.0430" ixy="0" ixz="0" iyy="0.0430" iyz="0" izz="0.0430"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0613" length="0.04"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0613" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="r_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.3"/>
      <inertia ixx="0.0430" ixy="0" ixz="0" iyy="0.0430" iyz="0" izz="0.0430"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0613" length="0.04"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.0613" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="laser_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0010" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0010"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="torso_lift_link">
    <inertial>
      <origin xyz="-0.05 0 0.05" rpy="0 0 0"/>
      <mass value="10.8"/>
      <inertia ixx="0.1080" ixy="0" ixz="0" iyy="0.1080" iyz="0" izz="0.1080"/>
    </inertial>
    <visual>
      <origin xyz="-0.05 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.26 0.32 0.7"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.05 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.26 0.32 0.7"/></geometry>
    </collision>
  </link>
  <link name="head_pan_link">
    <inertial>
      <origin xyz="0.05 0 0.03" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.0220" ixy="0" ixz="0" iyy="0.0220" iyz="0" izz="0.0220"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.12 0.24 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.05 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.12 0.24 0.1"/></geometry>
    </collision>
  </link>
  <link name="head_tilt_link">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0090" ixy="0" ixz="0" iyy="0.0090" iyz="0" izz="0.0090"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.28 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.03 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.28 0.1"/></geometry>
    </collision>
  </link>
  <!-- The head camera's RGB frame and its optical frame (z along the axis, x right, y down),
       as fetch_description's robot has them: image data and detections are in the optical
       frame. -->
  <link name="head_camera_rgb_frame"/>
  <link name="head_camera_rgb_optical_frame"/>
  <link name="head_camera_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0010" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0010"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.1 0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.1 0.03"/></geometry>
    </collision>
  </link>
  <link name="shoulder_pan_link">
    <inertial>
      <origin xyz="0.06 0 0.03" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0250" ixy="0" ixz="0" iyy="0.0250" iyz="0" izz="0.0250"/>
    </inertial>
    <visual>
      <origin xyz="0.06 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.06 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="shoulder_lift_link">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.8"/>
      <inertia ixx="0.0280" ixy="0" ixz="0" iyy="0.0280" iyz="0" izz="0.0280"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.12 0.12"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.12 0.12"/></geometry>
    </collision>
  </link>
  <link name="upperarm_roll_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0230" ixy="0" ixz="0" iyy="0.0230" iyz="0" izz="0.0230"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.13 0.1 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.13 0.1 0.1"/></geometry>
    </collision>
  </link>
  <link name="elbow_flex_link">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="2.1"/>
      <inertia ixx="0.0210" ixy="0" ixz="0" iyy="0.0210" iyz="0" izz="0.0210"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.1"/></geometry>
    </collision>
  </link>
  <link name="forearm_roll_link">
    <inertial>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0160" ixy="0" ixz="0" iyy="0.0160" iyz="0" izz="0.0160"/>
    </inertial>
    <visual>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.09 0.09"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.06 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.09 0.09"/></geometry>
    </collision>
  </link>
  <link name="wrist_flex_link">
    <inertial>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0170" ixy="0" ixz="0" iyy="0.0170" iyz="0" izz="0.0170"/>
    </inertial>
    <visual>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.08 0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.08 0.08"/></geometry>
    </collision>
  </link>
  <link name="wrist_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0020" ixy="0" ixz="0" iyy="0.0020" iyz="0" izz="0.0020"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
    </collision>
  </link>
  <link name="gripper_link">
    <inertial>
      <origin xyz="-0.07 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0150" ixy="0" ixz="0" iyy="0.0150" iyz="0" izz="0.0150"/>
    </inertial>
    <visual>
      <origin xyz="-0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.14 0.06"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.07 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.14 0.06"/></geometry>
    </collision>
  </link>
  <link name="l_gripper_finger_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0008"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.015 0.025"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.015 0.025"/></geometry>
    </collision>
  </link>
  <link name="r_gripper_finger_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0008"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.015 0.025"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.015 0.025"/></geometry>
    </collision>
  </link>
  <joint name="l_wheel_joint" type="continuous">
    <origin xyz="0.0012 0.18738 0.0553" rpy="-1.5708 0 0"/>
    <parent link="base_link"/>
    <child link="l_wheel_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <joint name="r_wheel_joint" type="continuous">
    <origin xyz="0.0012 -0.18738 0.0553" rpy="-1.5708 0 0"/>
    <parent link="base_link"/>
    <child link="r_wheel_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <joint name="base_laser_joint" type="fixed">
    <origin xyz="0.235 0 0.2878" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="laser_link"/>
  </joint>
  <joint name="torso_lift_joint" type="prismatic">
    <origin xyz="-0.0869 0 0.3774" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="torso_lift_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.38615" effort="450.0" velocity="0.1"/>
  </joint>
  <joint name="head_pan_joint" type="revolute">
    <origin xyz="0.053125 0 0.603001" rpy="0 0 0"/>
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57" upper="1.57" effort="0.32" velocity="1.57"/>
  </joint>
  <joint name="head_tilt_joint" type="revolute">
    <origin xyz="0.14253 0 0.057999" rpy="0 0 0"/>
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.76" upper="1.45" effort="0.68" velocity="1.57"/>
  </joint>
  <joint name="head_camera_joint" type="fixed">
    <origin xyz="0.055 0 0.0225" rpy="0 0 0"/>
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
  </joint>
  <joint name="head_camera_rgb_joint" type="fixed">
    <origin xyz="0 0.02 0" rpy="0 0 0"/>
    <parent link="head_camera_link"/>
    <child link="head_camera_rgb_frame"/>
  </joint>
  <joint name="head_camera_rgb_optical_joint" type="fixed">
    <origin xyz="0 0 0" rpy="-1.57079632679 0 -1.57079632679"/>
    <parent link="head_camera_rgb_frame"/>
    <child link="head_camera_rgb_optical_frame"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0.1195 0 0.3486" rpy="0 0 0"/>
    <parent link="torso_lift_link"/>
    <child link="shoulder_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.256"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.454"/>
  </joint>
  <joint name="upperarm_roll_joint" type="continuous">
    <origin xyz="0.219 0 0" rpy="0 0 0"/>
    <parent link="shoulder_lift_link"/>
    <child link="upperarm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.571"/>
  </joint>
  <joint name="elbow_flex_joint" type="revolute">
    <origin xyz="0.133 0 0" rpy="0 0 0"/>
    <parent link="upperarm_roll_link"/>
    <child link="elbow_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.521"/>
  </joint>
  <joint name="forearm_roll_joint" type="continuous">
    <origin xyz="0.197 0 0" rpy="0 0 0"/>
    <parent link="elbow_flex_link"/>
    <child link="forearm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.571"/>
  </joint>
  <joint name="wrist_flex_joint" type="revolute">
    <origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <parent link="forearm_roll_link"/>
    <child link="wrist_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="2.268"/>
  </joint>
  <joint name="wrist_roll_joint" type="continuous">
    <origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <parent link="wrist_flex_link"/>
    <child link="wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="2.268"/>
  </joint>
  <joint name="gripper_axis" type="fixed">
    <origin xyz="0.16645 0 0" rpy="0 0 0"/>
    <parent link="wrist_roll_link"/>
    <child link="gripper_link"/>
  </joint>
  <joint name="l_gripper_finger_joint" type="prismatic">
    <origin xyz="0 0.015425 0" rpy="0 0 0"/>
    <parent link="gripper_link"/>
    <child link="l_gripper_finger_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.05" effort="60.0" velocity="0.05"/>
  </joint>
  <joint name="r_gripper_finger_joint" type="prismatic">
    <origin xyz="0 -0.015425 0" rpy="0 0 0"/>
    <parent link="gripper_link"/>
    <child link="r_gripper_finger_link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.05" effort="60.0" velocity="0.05"/>
  </joint>
</robot>
