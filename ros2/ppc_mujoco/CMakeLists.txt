# The ROS 2 interface package of ppc-mujoco's MCAP recordings. In a colcon workspace:
#   cp -r ros2/ppc_mujoco ~/ws/src/ && cd ~/ws && colcon build --packages-select ppc_mujoco
# then `ros2 bag info recordings/paper.mcap` / `ros2 bag play` decode /ppc/step and /ppc/events.
# msg/*.msg are generated from the package's field table: ppc-mujoco schema --ros2 ros2/ppc_mujoco/msg
cmake_minimum_required(VERSION 3.8)
project(ppc_mujoco)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Step.msg"
  "msg/Event.msg"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
