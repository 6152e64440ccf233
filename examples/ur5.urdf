<robot name="ur5">
  <link name="base_link" />
  <link name="link0" />
  <link name="link1" />
  <link name="link2" />
  <link name="link3" />
  <link name="link4" />
  <link name="link5" />
  <link name="link6" />
  <link name="tool" />
  <link name="link1_z" />
  <link name="link2_z" />
  <link name="link3_z" />
  <link name="link4_z" />
  <link name="link5_z" />
  <link name="link6_z" />
  <joint name="base_joint" type="fixed">
    <parent link="base_link" />
    <child link="link0" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
  <joint name="base" type="revolute">
    <parent link="link0" />
    <child link="link1_z" />
    <origin xyz="0 0 0.089159" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="base_x" type="fixed">
    <parent link="link1_z" />
    <child link="link1" />
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0" />
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1" />
    <child link="link2_z" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="shoulder_x" type="fixed">
    <parent link="link2_z" />
    <child link="link2" />
    <origin xyz="-0.425 0 0" rpy="0 0 0" />
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2" />
    <child link="link3_z" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="elbow_x" type="fixed">
    <parent link="link3_z" />
    <child link="link3" />
    <origin xyz="-0.39225 0 0" rpy="0 0 0" />
  </joint>
  <joint name="wrist_1" type="revolute">
    <parent link="link3" />
    <child link="link4_z" />
    <origin xyz="0 0 0.10915" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="wrist_1_x" type="fixed">
    <parent link="link4_z" />
    <child link="link4" />
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0" />
  </joint>
  <joint name="wrist_2" type="revolute">
    <parent link="link4" />
    <child link="link5_z" />
    <origin xyz="0 0 0.09465" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="wrist_2_x" type="fixed">
    <parent link="link5_z" />
    <child link="link5" />
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0" />
  </joint>
  <joint name="wrist_3" type="revolute">
    <parent link="link5" />
    <child link="link6_z" />
    <origin xyz="0 0 0.0823" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="0" velocity="0" />
  </joint>
  <joint name="wrist_3_x" type="fixed">
    <parent link="link6_z" />
    <child link="link6" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link6" />
    <child link="tool" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
</robot>
