# The secured deployment on Kubernetes: kubectl apply -k deploy/k8s
#
# Before: the namespace, and the ConfigMap and Secrets the manifests mount, made from the
# outputs of deploy/certs/make-dev-certs.sh and deploy/zenoh/make-*.sh (docs/deploy.md,
# "Kubernetes"): perimeter-scenario, perimeter-ca, perimeter-router, perimeter-clients.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: perimeter
labels:
  - pairs:
      app.kubernetes.io/part-of: perimeter
resources:
  - namespace.yaml
  - router.yaml
  - coordinator.yaml
  - agents.yaml
images:
  - name: perimeter
    newName: perimeter
    newTag: dev
