// Routing metadata: what a client sends on every call so that a proxy spreading runs over
// several hotfired instances (deploy/nginx/, docs/scaling.md) sends all of one run's calls to one
// instance. The keys are lowercase, as gRPC metadata keys must be.
//
//   x-hotfire-run-id:   the run's id, the proxy's hash key. hotfired checks it against the run a
//                       call concerns and refuses a mismatch (INVALID_ARGUMENT), and, with
//                       --require_routing_key, refuses CreateSession and StreamSamples without it.
//   x-hotfire-instance: Session.instance once the session exists; read by the proxy only, which
//                       keeps the run on its instance when the set of instances changes.
//
// The Python client (clients/python/hotfire_client/client.py) and the nginx configuration
// (deploy/nginx/make-upstreams.py) spell the same keys.
//
// Constants only; thread-safe.
#ifndef HOTFIRE_PROTOCOL_ROUTING_METADATA_H_
#define HOTFIRE_PROTOCOL_ROUTING_METADATA_H_

namespace hotfire::protocol {

inline constexpr char kRunIdMetadata[] = "x-hotfire-run-id";
inline constexpr char kInstanceMetadata[] = "x-hotfire-instance";

}  // namespace hotfire::protocol

#endif  // HOTFIRE_PROTOCOL_ROUTING_METADATA_H_
