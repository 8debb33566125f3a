#!/bin/sh
# As the official image's entrypoint: without a configuration file Redis' protected mode
# would refuse the other containers, so it is turned off; the server runs as user redis.
set -e
if [ "$1" = redis-server ]; then
  shift
  exec runuser -u redis -- redis-server --protected-mode no "$@"
fi
exec "$@"
