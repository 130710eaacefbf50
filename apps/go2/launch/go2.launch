<!-- travexplorer-go2 on the robot (docs/go2.md). Start roscore on the
     workstation, FAST-LIO2 (livox_ros_driver2 + fast_lio mapping_mid360),
     realsense2_camera rs_camera.launch align_depth:=true, the pan-tilt head
     driver and the model servers first. -->
<launch>
  <arg name="config" default="$(find travexplorer_go2)/config/go2.yaml"/>
  <arg name="target" default="chair"/>
  <arg name="output" default="cmd_vel"/>        <!-- cmd_vel | dds -->
  <arg name="perception" default="http"/>       <!-- http | none -->
  <arg name="dry_run" default="false"/>
  <arg name="report" default="$(env HOME)/go2_results.jsonl"/>
  <arg name="rviz" default="false"/>

  <node pkg="travexplorer_go2" type="travexplorer-go2" name="travexplorer_go2" output="screen" required="true"
        args="--config $(arg config) --target $(arg target) --output $(arg output)
              --perception $(arg perception) --report $(arg report) $(eval '--dry-run' if arg('dry_run') else '')"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find travexplorer_go2)/rviz/go2.rviz"/>
</launch>
