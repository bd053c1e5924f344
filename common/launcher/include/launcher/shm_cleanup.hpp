#pragma once
// Removal of the Fast DDS shared-memory files that killed processes leave in /dev/shm.
//
// Fast DDS keeps, per listening port P, "fastrtps_portP" (the port), "fastrtps_portP_el" (its
// listener's lock) and "sem.fastrtps_portP_mutex"; per participant a segment "fastrtps_<id>" with
// its lock "fastrtps_<id>_el". A process killed with SIGKILL leaves them all. `fastdds shm clean`
// removes segments and ports whose lock nobody holds, but leaves ports that have no lock file at
// all (seen with Fast DDS 2.9 when a restarted participant took over a killed one's port).
// This function runs `fastdds shm clean` and then removes, within the ports of one DDS domain,
// every port file without a lock file. Call it only after every participant of that domain on
// this host has stopped.
#include <string>
#include <vector>

namespace airhockey::launcher {

/// The UDP/SHM port range of a DDS domain (RTPS well-known ports: 7400 + 250 d + offsets).
struct PortRange {
  int first = 0;
  int last = 0;
};
PortRange domain_ports(int domain_id);

/// Removes the domain's port files that have no lock file (no listener holds them), with their
/// mutexes. Safe beside live participants: a live listener always holds its port's lock file.
/// Fast DDS 2.9 leaves such files when a participant sends to a peer's port just after the peer
/// stopped (the send re-creates the port). Returns the names removed.
std::vector<std::string> remove_lockless_ports(int domain_id, const std::string& shm_dir = "/dev/shm");

/// Runs `fastdds shm clean` (if installed), then remove_lockless_ports. Only once every
/// participant of this host has stopped (see above). Returns the names it removed itself.
std::vector<std::string> clean_shared_memory(int domain_id, const std::string& shm_dir = "/dev/shm");

}  // namespace airhockey::launcher
