<!-- A docking campaign through the ROS nodes, one bag per trial:
     roslaunch agv_docking campaign.launch out_dir:=/tmp/campaign trials:=10 wall:=both -->
<launch>
  <arg name="out_dir"/>
  <arg name="trials" default="10"/>
  <arg name="seed" default="0"/>
  <arg name="wall" default="both"/>
  <arg name="controller" default="default"/>
  <arg name="config" default=""/>
  <arg name="real_time_factor" default="4.0"/>
  <arg name="noise" default="true"/>
  <arg name="max_retries" default="0"/>
  <arg name="sensor" default="pololu"/>
  <arg name="world" default=""/>
  <!-- CPUs of the nodes (see docking.launch); the recorder shares the docking node's -->
  <arg name="sim_cpus" default="0"/>
  <arg name="wheel_cpus" default="0"/>
  <arg name="docking_cpus" default="1"/>
  <arg name="runner_cpus" default="1"/>
  <arg name="lockstep_timeout_s" default="0.1"/>

  <include file="$(find agv_docking)/launch/docking.launch">
    <arg name="autostart" value="false"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="noise" value="$(arg noise)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="world" value="$(arg world)"/>
    <arg name="sim_cpus" value="$(arg sim_cpus)"/>
    <arg name="wheel_cpus" value="$(arg wheel_cpus)"/>
    <arg name="docking_cpus" value="$(arg docking_cpus)"/>
    <arg name="lockstep_timeout_s" value="$(arg lockstep_timeout_s)"/>
  </include>

  <node pkg="agv_docking" type="trial_runner_node.py" name="trial_runner" output="screen"
        required="true">
    <rosparam command="load" file="$(find agv_docking)/config/trial_runner.yaml"/>
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="trials" value="$(arg trials)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="wall" value="$(arg wall)"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="config" value="$(arg config)"/>
    <param name="noise" value="$(arg noise)"/>
    <param name="max_retries" value="$(arg max_retries)"/>
    <param name="sensor" value="$(arg sensor)"/>
    <param name="world" value="$(arg world)"/>
    <param name="cpus" value="$(arg runner_cpus)"/>
  </node>
</launch>
