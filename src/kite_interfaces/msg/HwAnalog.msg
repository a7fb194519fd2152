# Hardware seam (sim -> driver sim backend): the InterfaceKit 8/8/8 analog inputs as the Phidget reports them.
std_msgs/Header header
float64 main_current_ratio            # 1122 on the main drive: voltage ratio 0..1
float64 storage_current_ratio         # 1122 on the storage drive: voltage ratio 0..1
float64 battery_sensor_v              # 1135 on the battery: sensor volts 0..5
