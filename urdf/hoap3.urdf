<?xml version="1.0"?>
<!-- Fujitsu HOAP-3, written by tools/make_urdf.py from shared/hoap3_facts.md. Do not edit by hand. -->
<robot name="hoap3">
  <material name="dark"><color rgba="0.18 0.18 0.2 1"/></material>
  <material name="silver"><color rgba="0.78 0.8 0.84 1"/></material>
  <material name="blue"><color rgba="0.15 0.3 0.75 1"/></material>
  <material name="red"><color rgba="0.8 0.15 0.15 1"/></material>
  <material name="green"><color rgba="0.15 0.65 0.25 1"/></material>
  <link name="base_link">
    <inertial><origin xyz="0.01 0 0.02" rpy="0 0 0"/><mass value="0.417"/>
      <inertia ixx="0.000587275" ixy="0" ixz="0" iyy="0.00025715" iyz="0" izz="0.000670675"/></inertial>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.07 0.12 0.05"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.07 0.12 0.05"/></geometry></collision>
  </link>
  <link name="torso">
    <inertial><origin xyz="-0.0495 0.0009 0.084" rpy="0 0 0"/><mass value="3.26"/>
      <inertia ixx="0.0122" ixy="0" ixz="0" iyy="0.0176" iyz="0" izz="0.0157"/></inertial>
    <visual><origin xyz="-0.045 0 0.085" rpy="0 0 0"/><geometry><box size="0.11 0.16 0.16"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="-0.045 0 0.085" rpy="0 0 0"/><geometry><box size="0.11 0.16 0.16"/></geometry></collision>
  </link>
  <joint name="waist" type="revolute">
    <parent link="base_link"/><child link="torso"/>
    <origin xyz="0.035 0 0.055" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.000000000" upper="1.553343034" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="imu_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
  </link>
  <joint name="imu_joint" type="fixed">
    <parent link="torso"/><child link="imu_link"/>
    <origin xyz="-0.0325 0 0.07" rpy="0 0 0"/>
  </joint>
  <link name="neck">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.071"/>
      <inertia ixx="6.44917e-05" ixy="0" ixz="0" iyy="6.44917e-05" iyz="0" izz="1.065e-05"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.09"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="neck_joint" type="fixed">
    <parent link="torso"/><child link="neck"/>
    <origin xyz="-0.035 0 0.125" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <inertial><origin xyz="0.01 0 0.01" rpy="0 0 0"/><mass value="0.412"/>
      <inertia ixx="0.000621433" ixy="0" ixz="0" iyy="0.0005562" iyz="0" izz="0.000621433"/></inertial>
    <visual><origin xyz="0.01 0 0.01" rpy="0 0 0"/><geometry><box size="0.09 0.1 0.09"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0.01 0 0.01" rpy="0 0 0"/><geometry><box size="0.09 0.1 0.09"/></geometry></collision>
  </link>
  <joint name="head_joint" type="fixed">
    <parent link="neck"/><child link="head"/>
    <origin xyz="0.015 0 0.103" rpy="0 0 0"/>
  </joint>
  <link name="r_hip_yaw_link">
    <inertial><origin xyz="0 -0 0.012" rpy="0 0 0"/><mass value="0.0587"/>
      <inertia ixx="7.45979e-06" ixy="0" ixz="0" iyy="7.45979e-06" iyz="0" izz="8.805e-06"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.025"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.025"/></geometry></collision>
  </link>
  <joint name="r_hip_yaw" type="revolute">
    <parent link="base_link"/><child link="r_hip_yaw_link"/>
    <origin xyz="0 -0.039 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796327" upper="0.523598776" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_hip_roll_link">
    <inertial><origin xyz="0 -0 -0.005" rpy="0 0 0"/><mass value="0.21"/>
      <inertia ixx="5.6e-05" ixy="0" ixz="0" iyy="7.175e-05" iyz="0" izz="7.175e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.04 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/><child link="r_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.523598776" upper="0.349065850" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_thigh">
    <inertial><origin xyz="0 -0 -0.07" rpy="0 0 0"/><mass value="0.519"/>
      <inertia ixx="0.00033" ixy="0" ixz="0" iyy="0.00072" iyz="0" izz="0.00067"/></inertial>
    <visual><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.055 0.07"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.055 0.07"/></geometry></collision>
  </link>
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/><child link="r_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.413716694" upper="1.221730476" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_shank">
    <inertial><origin xyz="0 -0 -0.051" rpy="0 0 0"/><mass value="0.328"/>
      <inertia ixx="0.000369683" ixy="0" ixz="0" iyy="0.000369683" iyz="0" izz="0.000136667"/></inertial>
    <visual><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.105"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.105"/></geometry></collision>
  </link>
  <joint name="r_knee" type="revolute">
    <parent link="r_thigh"/><child link="r_shank"/>
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.000000000" upper="2.251474735" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_ankle_pitch_link">
    <inertial><origin xyz="0 -0 0" rpy="0 0 0"/><mass value="0.195"/>
      <inertia ixx="5.89062e-05" ixy="0" ixz="0" iyy="5.89062e-05" iyz="0" izz="6.58125e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.045 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.045 0.04"/></geometry></collision>
  </link>
  <joint name="r_ankle_pitch" type="revolute">
    <parent link="r_shank"/><child link="r_ankle_pitch_link"/>
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.047197551" upper="1.047197551" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_ankle">
    <inertial><origin xyz="0.008 -0 -0.029" rpy="0 0 0"/><mass value="0.154"/>
      <inertia ixx="7.99388e-05" ixy="0" ixz="0" iyy="0.000161238" iyz="0" izz="0.000218077"/></inertial>
    <visual><origin xyz="0.014 -0.005 -0.0325" rpy="0 0 0"/><geometry><box size="0.108 0.073 0.006"/></geometry><material name="green"/></visual>
    <collision><origin xyz="0.014 -0.005 -0.0325" rpy="0 0 0"/><geometry><box size="0.108 0.073 0.006"/></geometry></collision>
    <visual><origin xyz="0 0 -0.018" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.025"/></geometry><material name="green"/></visual>
  </link>
  <joint name="r_ankle_roll" type="revolute">
    <parent link="r_ankle_pitch_link"/><child link="r_ankle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.418879020" upper="0.418879020" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_sole">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
  </link>
  <joint name="r_sole_joint" type="fixed">
    <parent link="r_ankle"/><child link="r_sole"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="r_fsr_front_outer">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="r_fsr_front_outer_joint" type="fixed">
    <parent link="r_ankle"/><child link="r_fsr_front_outer"/>
    <origin xyz="0.0555 -0.0285 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="r_fsr_front_inner">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="r_fsr_front_inner_joint" type="fixed">
    <parent link="r_ankle"/><child link="r_fsr_front_inner"/>
    <origin xyz="0.0555 0.0185 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="r_fsr_back_outer">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="r_fsr_back_outer_joint" type="fixed">
    <parent link="r_ankle"/><child link="r_fsr_back_outer"/>
    <origin xyz="-0.0275 -0.0285 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="r_fsr_back_inner">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="r_fsr_back_inner_joint" type="fixed">
    <parent link="r_ankle"/><child link="r_fsr_back_inner"/>
    <origin xyz="-0.0275 0.0185 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="l_hip_yaw_link">
    <inertial><origin xyz="0 0 0.012" rpy="0 0 0"/><mass value="0.0587"/>
      <inertia ixx="7.45979e-06" ixy="0" ixz="0" iyy="7.45979e-06" iyz="0" izz="8.805e-06"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.025"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.03 0.025"/></geometry></collision>
  </link>
  <joint name="l_hip_yaw" type="revolute">
    <parent link="base_link"/><child link="l_hip_yaw_link"/>
    <origin xyz="0 0.039 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.523598776" upper="1.570796327" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_hip_roll_link">
    <inertial><origin xyz="0 0 -0.005" rpy="0 0 0"/><mass value="0.21"/>
      <inertia ixx="5.6e-05" ixy="0" ixz="0" iyy="7.175e-05" iyz="0" izz="7.175e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.04 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.05 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/><child link="l_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.349065850" upper="0.523598776" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_thigh">
    <inertial><origin xyz="0 0 -0.07" rpy="0 0 0"/><mass value="0.519"/>
      <inertia ixx="0.00033" ixy="0" ixz="0" iyy="0.00072" iyz="0" izz="0.00067"/></inertial>
    <visual><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.055 0.07"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.055 0.07"/></geometry></collision>
  </link>
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/><child link="l_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.413716694" upper="1.221730476" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_shank">
    <inertial><origin xyz="0 0 -0.051" rpy="0 0 0"/><mass value="0.328"/>
      <inertia ixx="0.000369683" ixy="0" ixz="0" iyy="0.000369683" iyz="0" izz="0.000136667"/></inertial>
    <visual><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.105"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.0525" rpy="0 0 0"/><geometry><box size="0.05 0.05 0.105"/></geometry></collision>
  </link>
  <joint name="l_knee" type="revolute">
    <parent link="l_thigh"/><child link="l_shank"/>
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.000000000" upper="2.251474735" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_ankle_pitch_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.195"/>
      <inertia ixx="5.89062e-05" ixy="0" ixz="0" iyy="5.89062e-05" iyz="0" izz="6.58125e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.045 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.045 0.045 0.04"/></geometry></collision>
  </link>
  <joint name="l_ankle_pitch" type="revolute">
    <parent link="l_shank"/><child link="l_ankle_pitch_link"/>
    <origin xyz="0 0 -0.105" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.047197551" upper="1.047197551" effort="4.5" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_ankle">
    <inertial><origin xyz="0.008 0 -0.029" rpy="0 0 0"/><mass value="0.154"/>
      <inertia ixx="7.99388e-05" ixy="0" ixz="0" iyy="0.000161238" iyz="0" izz="0.000218077"/></inertial>
    <visual><origin xyz="0.014 0.005 -0.0325" rpy="0 0 0"/><geometry><box size="0.108 0.073 0.006"/></geometry><material name="red"/></visual>
    <collision><origin xyz="0.014 0.005 -0.0325" rpy="0 0 0"/><geometry><box size="0.108 0.073 0.006"/></geometry></collision>
    <visual><origin xyz="0 0 -0.018" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.025"/></geometry><material name="red"/></visual>
  </link>
  <joint name="l_ankle_roll" type="revolute">
    <parent link="l_ankle_pitch_link"/><child link="l_ankle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.418879020" upper="0.418879020" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_sole">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
  </link>
  <joint name="l_sole_joint" type="fixed">
    <parent link="l_ankle"/><child link="l_sole"/>
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="l_fsr_front_outer">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="l_fsr_front_outer_joint" type="fixed">
    <parent link="l_ankle"/><child link="l_fsr_front_outer"/>
    <origin xyz="0.0555 0.0285 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="l_fsr_front_inner">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="l_fsr_front_inner_joint" type="fixed">
    <parent link="l_ankle"/><child link="l_fsr_front_inner"/>
    <origin xyz="0.0555 -0.0185 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="l_fsr_back_outer">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="l_fsr_back_outer_joint" type="fixed">
    <parent link="l_ankle"/><child link="l_fsr_back_outer"/>
    <origin xyz="-0.0275 0.0285 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="l_fsr_back_inner">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0001"/>
      <inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><sphere radius="0.004"/></geometry></collision>
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0"/><stiffness value="100000"/><damping value="1000"/></contact>
  </link>
  <joint name="l_fsr_back_inner_joint" type="fixed">
    <parent link="l_ankle"/><child link="l_fsr_back_inner"/>
    <origin xyz="-0.0275 -0.0185 -0.04" rpy="0 0 0"/>
  </joint>
  <link name="r_shoulder_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.21"/>
      <inertia ixx="7.175e-05" ixy="0" ixz="0" iyy="5.6e-05" iyz="0" izz="7.175e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.04"/></geometry></collision>
  </link>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="r_shoulder_link"/>
    <origin xyz="-0.035 -0.111 0.125" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796327" upper="2.617993878" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_shoulder_roll_link">
    <inertial><origin xyz="0 0 -0.02" rpy="0 0 0"/><mass value="0.234"/>
      <inertia ixx="7.995e-05" ixy="0" ixz="0" iyy="7.995e-05" iyz="0" izz="6.24e-05"/></inertial>
    <visual><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.05"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.05"/></geometry></collision>
  </link>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder_link"/><child link="r_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.658062789" upper="0.000000000" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_upper_arm">
    <inertial><origin xyz="0 0 -0.06" rpy="0 0 0"/><mass value="0.1965"/>
      <inertia ixx="0.000158838" ixy="0" ixz="0" iyy="0.000158838" iyz="0" izz="5.24e-05"/></inertial>
    <visual><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.09"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.09"/></geometry></collision>
  </link>
  <joint name="r_shoulder_yaw" type="revolute">
    <parent link="r_shoulder_roll_link"/><child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796327" upper="1.570796327" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_forearm">
    <inertial><origin xyz="0 0 -0.07" rpy="0 0 0"/><mass value="0.216"/>
      <inertia ixx="0.00032625" ixy="0" ixz="0" iyy="0.00032625" iyz="0" izz="4.41e-05"/></inertial>
    <visual><origin xyz="0 0 -0.07" rpy="0 0 0"/><geometry><box size="0.035 0.035 0.13"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.07" rpy="0 0 0"/><geometry><box size="0.035 0.035 0.13"/></geometry></collision>
  </link>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/><child link="r_forearm"/>
    <origin xyz="0 0 -0.111" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.989675347" upper="0.000000000" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="r_hand">
    <inertial><origin xyz="0 0 -0.02" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="2.41667e-06" ixy="0" ixz="0" iyy="2.83333e-06" iyz="0" izz="1.08333e-06"/></inertial>
    <visual><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><box size="0.03 0.02 0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><box size="0.03 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="r_wrist_joint" type="fixed">
    <parent link="r_forearm"/><child link="r_hand"/>
    <origin xyz="0 0 -0.121" rpy="0 0 0"/>
  </joint>
  <link name="l_shoulder_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.21"/>
      <inertia ixx="7.175e-05" ixy="0" ixz="0" iyy="5.6e-05" iyz="0" izz="7.175e-05"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.04"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.05 0.04"/></geometry></collision>
  </link>
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="l_shoulder_link"/>
    <origin xyz="-0.035 0.111 0.125" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.570796327" upper="2.617993878" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_shoulder_roll_link">
    <inertial><origin xyz="0 0 -0.02" rpy="0 0 0"/><mass value="0.234"/>
      <inertia ixx="7.995e-05" ixy="0" ixz="0" iyy="7.995e-05" iyz="0" izz="6.24e-05"/></inertial>
    <visual><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.05"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.02" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.05"/></geometry></collision>
  </link>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder_link"/><child link="l_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.000000000" upper="1.658062789" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_upper_arm">
    <inertial><origin xyz="0 0 -0.06" rpy="0 0 0"/><mass value="0.1965"/>
      <inertia ixx="0.000158838" ixy="0" ixz="0" iyy="0.000158838" iyz="0" izz="5.24e-05"/></inertial>
    <visual><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.09"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><box size="0.04 0.04 0.09"/></geometry></collision>
  </link>
  <joint name="l_shoulder_yaw" type="revolute">
    <parent link="l_shoulder_roll_link"/><child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796327" upper="1.570796327" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_forearm">
    <inertial><origin xyz="0 0 -0.07" rpy="0 0 0"/><mass value="0.216"/>
      <inertia ixx="0.00032625" ixy="0" ixz="0" iyy="0.00032625" iyz="0" izz="4.41e-05"/></inertial>
    <visual><origin xyz="0 0 -0.07" rpy="0 0 0"/><geometry><box size="0.035 0.035 0.13"/></geometry><material name="silver"/></visual>
    <collision><origin xyz="0 0 -0.07" rpy="0 0 0"/><geometry><box size="0.035 0.035 0.13"/></geometry></collision>
  </link>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/><child link="l_forearm"/>
    <origin xyz="0 0 -0.111" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.989675347" upper="0.000000000" effort="3.0" velocity="5.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="l_hand">
    <inertial><origin xyz="0 0 -0.02" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="2.41667e-06" ixy="0" ixz="0" iyy="2.83333e-06" iyz="0" izz="1.08333e-06"/></inertial>
    <visual><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><box size="0.03 0.02 0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.025" rpy="0 0 0"/><geometry><box size="0.03 0.02 0.05"/></geometry></collision>
  </link>
  <joint name="l_wrist_joint" type="fixed">
    <parent link="l_forearm"/><child link="l_hand"/>
    <origin xyz="0 0 -0.121" rpy="0 0 0"/>
  </joint>
</robot>
