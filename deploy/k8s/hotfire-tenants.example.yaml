# The tenants Secret. This example carries deploy/tenants.example.json's demo tenants, whose
# tokens are published (deploy/tenants.example.tokens.txt): replace it with your own file
# (`hotfire tenants hash-token` hashes a token; docs/tenants.md) before any real use:
#   kubectl create secret generic hotfire-tenants --from-file=tenants.json=my-tenants.json
apiVersion: v1
kind: Secret
metadata:
  name: hotfire-tenants
  labels:
    app.kubernetes.io/name: hotfired
    app.kubernetes.io/part-of: hotfire
type: Opaque
stringData:
  tenants.json: |
    REPLACE_WITH_YOUR_TENANTS_JSON
