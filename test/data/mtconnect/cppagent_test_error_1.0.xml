<?xml version="1.0" encoding="UTF-8"?>
<MTConnectError xmlns:m="urn:mtconnect.com:MTConnectError:1.0" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xmlns="urn:mtconnect.com:MTConnectError:1.0" xsi:schemaLocation="urn:mtconnect.com:MTConnectError:1.0 /schemas/MTConnectError.xsd">
  <Header creationTime="" sender="localhost" instanceId="" bufferSize="" version="1.0" />
  <Error errorCode=""></Error>
</MTConnectError>
