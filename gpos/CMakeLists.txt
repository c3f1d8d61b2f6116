# Components, in dependency order (each folder one library target, see docs/architecture.md).
add_subdirectory(core)
add_subdirectory(testing)
add_subdirectory(io)
add_subdirectory(calib)
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(data)
# The detector (issue 3): LibTorch network, runtime stage, training and metrics.
add_subdirectory(nn)
add_subdirectory(stages/common)
add_subdirectory(stages/detector)
# 2D hand landmarks: heatmap codec (torch-free).
add_subdirectory(stages/hands)
# Runtime pieces (depth at the ring, scanner mapping, tracker, latest-frame slot) and the duty cycle.
add_subdirectory(pipeline)
add_subdirectory(workflow)
# The patient table: controller interface, Modbus TCP client/server, simulated table (issue 6).
add_subdirectory(control)
add_subdirectory(train)
