# Hardware seam (sim -> driver sim backend): one position-change event of the HighSpeed Encoder 1047.
std_msgs/Header header
int64 position                        # accumulated position, counts (4096 per motor rev)
int32 position_change                 # counts since the previous event
float64 time_change_ms                # ms since the previous event, as the Phidget reports it
float64 event_time_s                  # device time of this event, s
