# vortexd on Kubernetes (deploy/README.md): three replicas with stable names behind an nginx
# router that sends every call of a session to the replica holding it.
#   kubectl apply -k deploy/k8s/base
# The router configuration (router-configmap.yaml) is rendered by deploy/nginx/render.py --k8s for
# this namespace and these replica names; re-render it when an overlay changes either.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: vortexd
labels:
  - pairs:
      app.kubernetes.io/part-of: vortexd
resources:
  - namespace.yaml
  - vortexd-configmap.yaml
  - vortexd-statefulset.yaml
  - vortexd-services.yaml
  - vortexd-pdb.yaml
  - router-configmap.yaml
  - router-deployment.yaml
  - router-service.yaml
  - router-pdb.yaml
images:
  - name: vortexd
    newName: vortexd
    newTag: 0.1.0
