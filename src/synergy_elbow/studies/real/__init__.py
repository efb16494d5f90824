"""Real people: the UE_ADLdatabase's right-arm trials measured against this project's angles."""
