apiVersion: v1
kind: Namespace
metadata:
  name: perimeter
  labels:
    # The pods run as an unprivileged user with a read-only root file system.
    pod-security.kubernetes.io/enforce: restricted
