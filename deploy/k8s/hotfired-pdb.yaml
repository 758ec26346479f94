# At most one instance down for voluntary disruptions (node drains, upgrades): the sessions of
# a draining instance finish or move while the others keep theirs.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: hotfired
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: hotfired
